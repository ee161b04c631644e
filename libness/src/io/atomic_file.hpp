// SPDX-License-Identifier: MIT
// Atomic file output: bytes go to "<path>.tmp.<pid>.<n>" in the same directory, are flushed,
// then renamed over <path>, so a reader never sees a half-written file. Internal to libness.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ness::io {

// A temporary path next to `path` (same directory, so rename() is atomic), unique per process
// and call: "<path>.tmp.<pid>.<n>" (matches the repository's *.tmp.* ignore pattern).
std::string TempPathFor(const std::string& path);

// Creates the parent directories of `path` (no-op when it has none). Throws IoError.
void CreateParentDirectories(const std::string& path);

// Writes `bytes` to `path` atomically (temporary file + rename). Throws IoError naming the file.
void WriteFileAtomic(const std::string& path, const std::vector<uint8_t>& bytes);
void WriteFileAtomic(const std::string& path, const std::string& text);

// Renames `from` to `to` (same file system), throwing IoError on failure.
void RenameFile(const std::string& from, const std::string& to);

}  // namespace ness::io
