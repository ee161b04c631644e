// SPDX-License-Identifier: MIT
// Fuzzes the homography benchmark inputs: the pair CSV (scene_name, image1, image2, h1 columns)
// and the 3x3 homography files (H_1_<j>) it names.
#include <cstdint>

#include "ness/eval/hpatches.hpp"

#include "fuzz/fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string dir = ness::fuzz::ScratchDir();
  const std::string csv = ness::fuzz::WriteScratch("pairs.csv", data, size);
  ness::fuzz::Parses([&] { (void)ness::ReadHomographyPairList(csv, dir); });
  const std::string h = ness::fuzz::WriteScratch("H_1_2", data, size);
  ness::fuzz::Parses([&] { (void)ness::ReadHomographyFile(h); });
  return 0;
}
