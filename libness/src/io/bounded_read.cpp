// SPDX-License-Identifier: MIT
// Bounded reads of regular files: open(O_NONBLOCK) so that a FIFO never blocks, fstat on the
// descriptor (no race between the check and the read), then read at most the limit + 1 bytes.
#include "libness/src/io/bounded_read.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "ness/error.hpp"

namespace ness::io {

namespace {

std::string KindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "is a directory";
  if (S_ISFIFO(mode)) return "not a regular file (a FIFO)";
  if (S_ISCHR(mode)) return "not a regular file (a character device)";
  if (S_ISBLK(mode)) return "not a regular file (a block device)";
  if (S_ISSOCK(mode)) return "not a regular file (a socket)";
  if (!S_ISREG(mode)) return "not a regular file";
  return "";
}

class Fd {
 public:
  explicit Fd(int fd) : fd_(fd) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

}  // namespace

std::string NotRegularFileReason(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return "";
  return KindOf(st.st_mode);
}

std::vector<uint8_t> ReadRegularFile(const std::string& path,
                                     uint64_t max_bytes,
                                     const std::string& what) {
  const Fd fd(::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY));
  if (fd.get() < 0) {
    const int e = errno;
    if (e == ENOENT) throw IoError(path + ": no such file");
    throw IoError(path + ": cannot read (" + std::strerror(e) + ")");
  }
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0)
    throw IoError(path + ": cannot read (" + std::string(std::strerror(errno)) + ")");
  const std::string kind = KindOf(st.st_mode);
  if (!kind.empty()) throw IoError(path + ": " + kind);
  const std::string limit =
      (what.empty() ? "the limit of " : what + " of ") + std::to_string(max_bytes) + " bytes";
  const auto size = static_cast<uint64_t>(st.st_size);
  if (size > max_bytes) {
    throw IoError(path + ": file is " + std::to_string(size) + " bytes, more than " + limit);
  }
  // Regular files ignore O_NONBLOCK; clear it anyway so that reads behave as usual.
  ::fcntl(fd.get(), F_SETFL, ::fcntl(fd.get(), F_GETFL) & ~O_NONBLOCK);
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  size_t have = 0;
  for (;;) {
    if (have == bytes.size()) {
      // The file may have grown since fstat: read on, but never past the limit.
      if (bytes.size() >= max_bytes + 1) break;
      bytes.resize(static_cast<size_t>(
          std::min<uint64_t>(max_bytes + 1, std::max<uint64_t>(4096, 2 * bytes.size()))));
    }
    const ssize_t n = ::read(fd.get(), bytes.data() + have, bytes.size() - have);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw IoError(path + ": read error (" + std::string(std::strerror(errno)) + ")");
    }
    if (n == 0) break;
    have += static_cast<size_t>(n);
  }
  if (have > max_bytes) {
    throw IoError(path + ": file grew past " + limit + " while it was read");
  }
  bytes.resize(have);
  return bytes;
}

}  // namespace ness::io
