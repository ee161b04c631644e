// SPDX-License-Identifier: MIT
// One writer per output: an exclusive advisory lock (flock) on "<output>.lock", held for the
// writer's lifetime, so that a second `ness extract` on the same output stops with a clear
// message instead of both reporting success over one run's images. The lock file holds the
// holder's PID (for that message) and is removed on release. Internal to libness.
#pragma once

#include <optional>
#include <string>

namespace ness::io {

class OutputLock {
 public:
  // "<output><tag>.lock" (trailing '/' of a directory output dropped; `tag` tells apart
  // writers of one output that may run side by side, the shards of a folder: ".1-of-3").
  static std::string PathFor(const std::string& output, const std::string& tag = "");

  // Creates the lock file's folder when needed and takes the lock without waiting. Throws
  // IoError "<output> is being written by another process (pid N, lock file <path>); wait for
  // it to finish or choose another output" when another process (or writer) holds it.
  explicit OutputLock(const std::string& output, const std::string& tag = "");
  // Whether a writer holds the lock of `output` now (its lock file exists and is locked), without
  // creating anything: "pid N" (or "pid unknown") of the holder, nullopt when none does.
  static std::optional<std::string> Holder(const std::string& output, const std::string& tag = "");
  ~OutputLock();
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;

  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace ness::io
