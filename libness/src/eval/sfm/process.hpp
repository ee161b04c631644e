// SPDX-License-Identifier: MIT
// Internal: runs an external program (COLMAP) with its output appended to a log file.
#pragma once

#include <string>
#include <vector>

namespace ness::sfm {

// Runs argv[0] (searched in PATH) with argv, stdin from /dev/null, stdout and stderr appended to
// log_path, and waits. Returns the exit status (128 + signal when killed). Throws IoError when the
// program cannot be started (naming it) or the log cannot be opened.
int RunProcess(const std::vector<std::string>& argv, const std::string& log_path);

// The last `max_lines` lines of a text file ("" when unreadable).
std::string TailOfFile(const std::string& path, int max_lines);

}  // namespace ness::sfm
