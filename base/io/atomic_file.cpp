// SPDX-License-Identifier: MIT
// Temporary-file-then-rename writes (POSIX rename(2) replaces the target atomically), atomic
// copies, and the clean-up of temporary files left by processes that ended.
#include "base/io/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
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

void CopyFileAtomic(const std::string& from, const std::string& to) {
  const std::string tmp = TempPathFor(to);
  std::error_code ec;
  fs::copy_file(from, tmp, fs::copy_options::overwrite_existing, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError(to + ": cannot write a copy (" + tmp + "): " + ec.message());
  }
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  const bool synced = fd >= 0 && ::fsync(fd) == 0;
  const int sync_errno = errno;
  if (fd >= 0) ::close(fd);
  if (!synced) {
    std::remove(tmp.c_str());
    throw IoError(to + ": cannot flush a copy to disk: " + std::strerror(sync_errno));
  }
  RenameFile(tmp, to);
}

bool ParseTempName(const std::string& filename, std::string* base, long* pid) {
  const size_t at = filename.rfind(".tmp.");
  if (at == std::string::npos || at == 0) return false;
  const std::string rest = filename.substr(at + 5);
  const size_t dot = rest.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == rest.size()) return false;
  for (size_t i = 0; i < rest.size(); ++i) {
    if (i != dot && !std::isdigit(static_cast<unsigned char>(rest[i]))) return false;
  }
  if (dot > 9) return false;  // not a PID
  if (base) *base = filename.substr(0, at);
  if (pid) *pid = std::stol(rest.substr(0, dot));
  return true;
}

std::vector<std::string> RemoveStaleTempFiles(
    const std::string& dir,
    bool recursive,
    const std::string& base,
    const std::function<bool(const std::string& relative)>& owned) {
  std::vector<std::string> removed;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return removed;
  auto consider = [&](const fs::directory_entry& e) {
    std::error_code fec;
    if (!e.is_regular_file(fec)) return;
    std::string name_base;
    long pid = 0;
    if (!ParseTempName(e.path().filename().string(), &name_base, &pid)) return;
    if (!base.empty() && name_base != base) return;
    if (owned) {
      const fs::path relative = e.path().parent_path().lexically_relative(dir) / name_base;
      if (!owned(relative.lexically_normal().generic_string())) return;
    }
    // kill(pid, 0) fails with ESRCH only when no such process exists.
    if (pid <= 0 || pid == ::getpid() || ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH)
      return;
    if (fs::remove(e.path(), fec)) removed.push_back(e.path().string());
  };
  if (recursive) {
    fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec);
    for (; !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) consider(*it);
  } else {
    fs::directory_iterator it(dir, ec);
    for (; !ec && it != fs::directory_iterator(); it.increment(ec)) consider(*it);
  }
  return removed;
}

}  // namespace ness::io
