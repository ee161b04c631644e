// SPDX-License-Identifier: MIT
// Fuzzes the pose pair lists: the text format (38 fields a line) and the CSV layouts (IMC-PT,
// MegaDepth, ScanNet), whose rows name calibration files. The scratch folder holds one valid
// calibration file of each kind (c.h5, c.npz, scene/pose/0.txt with scene/intrinsic/) so that
// rows naming them reach the code past the calibration readers.
#include <cstdint>
#include <fstream>

#include "ness/eval/pose_pairs.hpp"

#include "fuzz/fuzz_util.hpp"
#include "libness/src/eval/pose/calibration_io.hpp"

namespace {

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) std::abort();
}

void MakeCalibrationFiles(const std::string& dir) {
  namespace pi = ness::pose_internal;
  pi::Calibration c;
  c.K = cv::Matx33d(500, 0, 320, 0, 500, 240, 0, 0, 1);
  c.t = cv::Vec3d(0.1, 0.2, 0.3);
  pi::WriteImcPtCalibration(dir + "/c.h5", c);
  pi::WriteMegaDepthCalibration(dir + "/c.npz", c);
  std::filesystem::create_directories(dir + "/scene/pose");
  std::filesystem::create_directories(dir + "/scene/intrinsic");
  WriteText(dir + "/scene/pose/0.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  WriteText(dir + "/scene/pose/1.txt", "1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  WriteText(dir + "/scene/intrinsic/intrinsic_color.txt",
            "500 0 320 0\n0 500 240 0\n0 0 1 0\n0 0 0 1\n");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool made = [] {
    MakeCalibrationFiles(ness::fuzz::ScratchDir());
    return true;
  }();
  (void)made;
  const std::string dir = ness::fuzz::ScratchDir();
  const std::string txt = ness::fuzz::WriteScratch("pairs.txt", data, size);
  ness::fuzz::Parses([&] { (void)ness::LoadPosePairs(txt); });
  const std::string csv = ness::fuzz::WriteScratch("pairs.csv", data, size);
  ness::fuzz::Parses([&] { (void)ness::LoadPosePairs(csv, dir); });
  ness::fuzz::Parses([&] { (void)ness::LoadPosePairs(csv, dir, ness::PoseLayout::kScanNet); });
  return 0;
}
