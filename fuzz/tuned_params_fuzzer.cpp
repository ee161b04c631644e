// SPDX-License-Identifier: MIT
// Fuzzes the tuned-parameters JSON that `ness eval homography|pose --params` reads.
#include <cstdint>

#include "cli/commands.hpp"
#include "fuzz/fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = ness::fuzz::WriteScratch("params.json", data, size);
  ness::fuzz::Parses([&] { (void)ness::cli::ReadTunedParams(path); });
  return 0;
}
