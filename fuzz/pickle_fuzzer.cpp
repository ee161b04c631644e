// SPDX-License-Identifier: MIT
// Fuzzes the pickle interpreter behind .npy object arrays: the pickled dict of arrays
// (MegaDepth calibration) and the dict keyed by pairs of integers (IMC-PT pair files).
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.hpp"
#include "libness/src/io/pickle.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  ness::fuzz::Parses([&] { (void)ness::io::ParsePickledArrayDict(bytes, "fuzz.pickle"); });
  ness::fuzz::Parses([&] { (void)ness::io::ParsePickledPairDict(bytes, "fuzz.pickle"); });
  return 0;
}
