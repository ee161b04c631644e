// SPDX-License-Identifier: MIT
// Fuzzes the .npy reader (numeric, string and pickled object arrays): any bytes parse or throw
// ness::Error.
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.hpp"
#include "libness/src/io/npy.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  ness::fuzz::Parses([&] { (void)ness::io::ParseNpy(bytes, "fuzz.npy"); });
  return 0;
}
