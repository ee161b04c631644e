// SPDX-License-Identifier: MIT
// Fuzzes the calibration readers: MegaDepth .npy (pickled dict) and .npz archives, and the
// whitespace-separated matrix text of ScanNet (4 x 4 and 3 x 3). The first byte picks the reader
// (HDF5 calibration files are fuzzed by hdf5_fuzzer).
#include <cstdint>

#include "fuzz/fuzz_util.hpp"
#include "libness/src/eval/pose/calibration_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace pi = ness::pose_internal;
  if (size == 0) return 0;
  const uint8_t which = data[0] % 4;
  ++data;
  --size;
  if (which == 0) {
    const std::string path = ness::fuzz::WriteScratch("calib.npy", data, size);
    ness::fuzz::Parses([&] { (void)pi::ReadMegaDepthCalibration(path); });
  } else if (which == 1) {
    const std::string path = ness::fuzz::WriteScratch("calib.npz", data, size);
    ness::fuzz::Parses([&] { (void)pi::ReadMegaDepthCalibration(path); });
  } else {
    const std::string path = ness::fuzz::WriteScratch("pose.txt", data, size);
    const int n = which == 2 ? 4 : 3;
    ness::fuzz::Parses([&] { (void)pi::ReadMatrixText(path, n, n); });
  }
  return 0;
}
