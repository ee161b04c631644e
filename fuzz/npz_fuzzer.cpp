// SPDX-License-Identifier: MIT
// Fuzzes the .npz reader (zip archive, stored or deflated entries, CRC-checked) and the .npy
// parser on every entry it returns.
#include <cstdint>
#include <map>
#include <string>

#include "fuzz/fuzz_util.hpp"
#include "libness/src/io/npy.hpp"
#include "libness/src/io/npz.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = ness::fuzz::WriteScratch("fuzz.npz", data, size);
  std::map<std::string, std::string> entries;
  if (!ness::fuzz::Parses([&] { entries = ness::io::ReadNpzEntries(path); })) return 0;
  for (const auto& entry : entries) {
    ness::fuzz::Parses([&] { (void)ness::io::ParseNpy(entry.second, "fuzz.npz:" + entry.first); });
  }
  return 0;
}
