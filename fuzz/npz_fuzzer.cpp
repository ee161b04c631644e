// SPDX-License-Identifier: MIT
// Fuzzes the .npz reader (zip archive, stored or deflated entries, CRC-checked) and the .npy
// parser on every entry it returns.
#include <cstdint>
#include <map>
#include <string>

#include "fuzz/fuzz_util.hpp"
#include "libness/src/pose/npy_reader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace pi = ness::pose_internal;
  const std::string path = ness::fuzz::WriteScratch("fuzz.npz", data, size);
  std::map<std::string, std::string> entries;
  if (!ness::fuzz::Parses([&] { entries = pi::ReadNpzEntries(path); })) return 0;
  for (const auto& entry : entries) {
    ness::fuzz::Parses([&] { (void)pi::ParseNpy(entry.second, "fuzz.npz:" + entry.first); });
  }
  return 0;
}
