// SPDX-License-Identifier: MIT
// Atomic file output: bytes go to "<path>.tmp.<pid>.<n>" in the same directory, are flushed,
// then renamed over <path>, so a reader never sees a half-written file. The one writer of this
// kind for every layer (base/).
#pragma once

#include <cstdint>
#include <functional>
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

// Copies `from` to a temporary file next to `to`, flushes it to disk (fsync) and renames it
// over `to`: `to` is at every moment either its previous version or a complete copy. Throws
// IoError naming the file and the reason (the temporary file is removed).
void CopyFileAtomic(const std::string& from, const std::string& to);

// Whether `filename` is a temporary file name of TempPathFor ("<base>.tmp.<pid>.<n>"); sets
// *base and *pid.
bool ParseTempName(const std::string& filename, std::string* base, long* pid);

// Removes the temporary files in `dir` (and below, when recursive) whose writer process no
// longer runs (its PID is gone), such as those of a run killed with SIGKILL; with `base`
// non-empty only those of "<base>.tmp.*"; with `owned` set only those whose file-to-be, as a
// '/'-separated path relative to `dir` ("sub/a.jpg.npz"), it accepts (a writer sharing the
// folder with writers on other machines, whose PIDs mean nothing here, removes only its own).
// Returns the paths removed. Never throws.
std::vector<std::string> RemoveStaleTempFiles(
    const std::string& dir,
    bool recursive,
    const std::string& base = "",
    const std::function<bool(const std::string& relative)>& owned = {});

}  // namespace ness::io
