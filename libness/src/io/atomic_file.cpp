// SPDX-License-Identifier: MIT
// Temporary-file-then-rename writes (POSIX rename(2) replaces the target atomically).
#include "libness/src/io/atomic_file.hpp"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "ness/error.hpp"

namespace ness::io {

namespace fs = std::filesystem;

std::string TempPathFor(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  return path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
}

void CreateParentDirectories(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw IoError(parent.string() + ": cannot create directory: " + ec.message());
}

void RenameFile(const std::string& from, const std::string& to) {
  if (std::rename(from.c_str(), to.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(from.c_str());
    throw IoError(to + ": cannot rename temporary file into place: " + reason);
  }
}

namespace {

void WriteBytesAtomic(const std::string& path, const void* data, size_t size) {
  CreateParentDirectories(path);
  const std::string tmp = TempPathFor(path);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw IoError(path + ": cannot open for writing: " + std::strerror(errno));
  const bool ok = (size == 0 || std::fwrite(data, 1, size, f) == size) && std::fflush(f) == 0;
  const int write_errno = errno;
  if (std::fclose(f) != 0 || !ok) {
    std::remove(tmp.c_str());
    throw IoError(path + ": write failed: " + std::strerror(ok ? errno : write_errno));
  }
  RenameFile(tmp, path);
}

}  // namespace

void WriteFileAtomic(const std::string& path, const std::vector<uint8_t>& bytes) {
  WriteBytesAtomic(path, bytes.data(), bytes.size());
}

void WriteFileAtomic(const std::string& path, const std::string& text) {
  WriteBytesAtomic(path, text.data(), text.size());
}

}  // namespace ness::io
