// SPDX-License-Identifier: MIT
// Reading input files safely: only regular files (a FIFO would block the reader, a device
// such as /dev/zero never ends), opened without blocking, with a size limit checked before
// and while reading. Internal to libness.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ness::io {

// "" when `path` names a regular file (following symlinks) or does not exist; else the reason:
// "is a directory", "not a regular file (a FIFO)", "... (a character device)", ...
std::string NotRegularFileReason(const std::string& path);

// The whole content of the regular file `path`, at most `max_bytes` bytes. Throws IoError
// "<path>: <reason>": no such file, is a directory, not a regular file (a FIFO), cannot read
// (<errno text>), file is N bytes, more than the limit of M bytes, read error (<errno text>).
// `what` names the limit in that message ("" : "the limit").
std::vector<uint8_t> ReadRegularFile(const std::string& path,
                                     uint64_t max_bytes,
                                     const std::string& what = "");

}  // namespace ness::io
