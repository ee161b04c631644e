// SPDX-License-Identifier: MIT
// Fuzzes the `ness train` checkpoint reader (a safetensors file with training metadata, read
// from a path): any bytes are read or refused with ness::Error.
#include <cstdint>

#include "fuzz/fuzz_util.hpp"
#include "libness/src/training/checkpoint.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = ness::fuzz::WriteScratch("checkpoint.safetensors", data, size);
  ness::fuzz::Parses([&] {
    const auto state = ness::training::ReadCheckpoint(path);
    (void)ness::training::ExtractModel(state);
  });
  return 0;
}
