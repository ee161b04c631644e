// SPDX-License-Identifier: MIT
// OutputLock: flock(LOCK_EX | LOCK_NB) on "<output>.lock". Removing the file on release races
// with a process that opened it just before: after taking the lock, the holder checks that the
// path still names the locked file (same inode) and retries otherwise, so two processes never
// both believe they hold it.
#include "libness/src/io/output_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"

namespace ness::io {

std::string OutputLock::PathFor(const std::string& output, const std::string& tag) {
  std::string base = output;
  while (base.size() > 1 && base.back() == '/') base.pop_back();
  return base + tag + ".lock";
}

OutputLock::OutputLock(const std::string& output, const std::string& tag)
    : path_(PathFor(output, tag)) {
  CreateParentDirectories(path_);
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      throw IoError(output + ": cannot create the lock file " + path_ + ": " +
                    std::strerror(errno));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      char holder[32] = {0};
      const ssize_t n = ::pread(fd, holder, sizeof holder - 1, 0);
      ::close(fd);
      if (e != EWOULDBLOCK) {
        throw IoError(output + ": cannot lock " + path_ + ": " + std::strerror(e));
      }
      std::string pid = n > 0 ? std::string(holder, static_cast<size_t>(n)) : "";
      while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
      throw IoError(output + " is being written by another process (" +
                    (pid.empty() ? std::string("pid unknown") : "pid " + pid) + ", lock file " +
                    path_ + "); wait for it to finish or choose another output");
    }
    struct stat held {
    }, named{};
    if (::fstat(fd, &held) == 0 && ::stat(path_.c_str(), &named) == 0 &&
        held.st_ino == named.st_ino && held.st_dev == named.st_dev) {
      const std::string pid = std::to_string(::getpid()) + "\n";
      if (::ftruncate(fd, 0) == 0) {
        [[maybe_unused]] const ssize_t w = ::pwrite(fd, pid.data(), pid.size(), 0);
      }
      fd_ = fd;
      return;
    }
    ::close(fd);  // the previous holder removed the file after we opened it: try again
  }
  throw IoError(output + ": cannot lock " + path_ + " (it keeps being replaced)");
}

std::optional<std::string> OutputLock::Holder(const std::string& output, const std::string& tag) {
  const std::string path = PathFor(output, tag);
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::nullopt;  // no lock file: no writer
  std::optional<std::string> holder;
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EWOULDBLOCK) {
      char text[32] = {0};
      const ssize_t n = ::pread(fd, text, sizeof text - 1, 0);
      std::string pid = n > 0 ? std::string(text, static_cast<size_t>(n)) : "";
      while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
      holder = pid.empty() ? std::string("pid unknown") : "pid " + pid;
    }
  } else {
    ::flock(fd, LOCK_UN);
  }
  ::close(fd);
  return holder;
}

OutputLock::~OutputLock() {
  if (fd_ < 0) return;
  ::unlink(path_.c_str());
  ::close(fd_);
}

}  // namespace ness::io
