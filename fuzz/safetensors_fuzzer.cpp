// SPDX-License-Identifier: MIT
// Fuzzes the safetensors reader (model files): any bytes parse or throw ness::Error; a file that
// parses serialises and parses back to the same bytes.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "fuzz/fuzz_util.hpp"
#include "host/nn/safetensors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace nn = ness::host::nn;
  const std::vector<uint8_t> bytes(data, data + size);
  nn::TensorFile file;
  if (!ness::fuzz::Parses([&] { file = nn::ParseSafetensors(bytes, "fuzz.safetensors"); })) {
    return 0;
  }
  const std::vector<uint8_t> once = nn::SerializeSafetensors(file);
  const std::vector<uint8_t> twice =
      nn::SerializeSafetensors(nn::ParseSafetensors(once, "fuzz.safetensors (rewritten)"));
  if (once != twice) std::abort();
  return 0;
}
