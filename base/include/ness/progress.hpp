// SPDX-License-Identifier: MIT
// The one progress-report type of ness: the libraries call it with one line of text (no
// newline) and print nothing themselves; the CLI prints the lines on stderr. Empty: no report.
#pragma once

#include <functional>
#include <string>

namespace ness {

using ProgressCallback = std::function<void(const std::string& line)>;

// Warnings met where no caller's callback reaches (an unusable program-cache entry, an OpenCL
// error ignored while releasing, an unreadable tuned-tiles file) go to one process-wide handler;
// the CLI's prints "ness: <line>" on stderr. None set: they are dropped. Thread-safe.
void SetWarningHandler(ProgressCallback handler);
// Calls the handler (never throws).
void Warn(const std::string& line) noexcept;

}  // namespace ness
