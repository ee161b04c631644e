// SPDX-License-Identifier: MIT
// Shared by the libFuzzer targets (docs/reliability.md, section Fuzzing): a per-process scratch
// folder on tmpfs for the parsers that take a path, and the rule every target checks: a parser
// given any bytes returns or throws a ness::Error; any other exception, a crash or a sanitizer
// report is a finding.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>

#include "ness/error.hpp"

namespace ness::fuzz {

// The scratch folder, created on first use and removed when the process exits.
inline const std::string& ScratchDir() {
  static const std::string dir = [] {
    std::error_code ec;
    const std::filesystem::path base =
        std::filesystem::is_directory("/dev/shm", ec) ? "/dev/shm" : "/tmp";
    const std::filesystem::path path = base / ("ness-fuzz." + std::to_string(getpid()));
    std::filesystem::create_directories(path, ec);
    static const std::string removed = path.string();
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(removed, ignored);
    });
    return path.string();
  }();
  return dir;
}

// Writes `size` bytes to `<scratch>/<name>` (replacing it) and returns the path.
inline std::string WriteScratch(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = ScratchDir() + "/" + name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) std::abort();  // the scratch folder is ours: a failure is a harness bug
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  if (std::fclose(f) != 0) std::abort();
  return path;
}

// Runs `parse`; a ness::Error is the expected way to refuse bad input, anything else escapes
// (libFuzzer reports an uncaught exception as a crash).
template <typename Fn>
bool Parses(Fn&& parse) {
  try {
    parse();
    return true;
  } catch (const ness::Error&) {
    return false;
  }
}

// Takes values from the front of a fuzz input; past its end every value is 0 / empty.
class InputReader {
 public:
  InputReader(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  uint64_t Bits64() {
    uint64_t v = 0;
    const size_t n = size_ < 8 ? size_ : 8;
    if (n > 0) std::memcpy(&v, data_, n);
    data_ += n;
    size_ -= n;
    return v;
  }
  uint8_t Byte() {
    if (size_ == 0) return 0;
    --size_;
    return *data_++;
  }
  // An integer in [lo, hi].
  int64_t Range(int64_t lo, int64_t hi) {
    const uint64_t span = static_cast<uint64_t>(hi - lo) + 1;
    return lo + static_cast<int64_t>(span == 0 ? Byte() : Byte() % span);
  }
  double Double() {
    const uint64_t bits = Bits64();
    double v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  // Up to `max` bytes as a string.
  std::string Text(size_t max) {
    const size_t n = static_cast<size_t>(Range(0, static_cast<int64_t>(max)));
    std::string s;
    for (size_t i = 0; i < n; ++i) s += static_cast<char>(Byte());
    return s;
  }

 private:
  const uint8_t* data_;
  size_t size_;
};

}  // namespace ness::fuzz
