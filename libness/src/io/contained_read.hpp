// SPDX-License-Identifier: MIT
// Runs a read of an untrusted file in a child process first, so that a crash inside a
// third-party parser (libhdf5 segfaults on some damaged files: docs/reliability.md, section
// Fuzzing) becomes a clear error naming the file instead of ending the whole run. Internal to
// libness.
#pragma once

#include <functional>
#include <string>

namespace ness::io {

// Forks; the child runs `read` (which may throw: that is a clean failure, left to the caller's
// own in-process read to report) and exits. Throws IoError naming `path` when the child dies by
// a signal, or runs longer than `timeout_seconds` (it is then killed). Returns normally when the
// child finished, whatever `read` found. Where fork fails (no processes left) the check is
// skipped. `read` must not touch OpenCL or threads: only the parser.
void CheckReadInChild(const std::string& path,
                      const std::string& what,
                      const std::function<void()>& read,
                      double timeout_seconds = 60);

}  // namespace ness::io
