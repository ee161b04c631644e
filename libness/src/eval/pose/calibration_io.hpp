// SPDX-License-Identifier: MIT
// Internal: calibration readers of the pose datasets: IMC-PT HDF5 (R, T, K), MegaDepth .npy
// (pickled dict {extrinsics, intrinsics}) and whitespace-separated matrix text (ScanNet).
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ness::pose_internal {

struct Calibration {
  cv::Matx33d K = cv::Matx33d::eye();
  cv::Matx33d R = cv::Matx33d::eye();  // world -> camera
  cv::Vec3d t = cv::Vec3d(0, 0, 0);
};

// A double dataset of an HDF5 file with exactly `count` elements. Throws IoError.
std::vector<double> ReadH5Doubles(const std::string& path,
                                  const std::string& dataset,
                                  size_t count);

// IMC-PT: datasets R (3x3), T (3), K (3x3). The reads run in a child process first, so that a
// crash of libhdf5 on a damaged file is an IoError naming it (see io::CheckReadInChild).
Calibration ReadImcPtCalibration(const std::string& path);
// The same reads in this process only (what the fuzz target exercises).
Calibration ParseImcPtCalibration(const std::string& path);
// MegaDepth: np.save'd dict (.npy) or np.savez archive (.npz) with 'extrinsics' (4x4 or 3x4
// world->camera) and 'intrinsics' (3x3).
Calibration ReadMegaDepthCalibration(const std::string& path);
// A rows x cols matrix of numbers in a text file (ScanNet pose / intrinsic files).
std::vector<double> ReadMatrixText(const std::string& path, int rows, int cols);

// Writes double datasets (name -> values, each stored 1-D when its shape is {n}, else rows x cols
// given by shape) into a new HDF5 file through a temporary file + rename. Throws IoError.
struct H5Dataset {
  std::string name;
  std::vector<size_t> shape;
  std::vector<double> values;
};
void WriteH5Doubles(const std::string& path, const std::vector<H5Dataset>& datasets);

// Writes an IMC-PT calibration file (datasets R 3x3, T 3, K 3x3).
void WriteImcPtCalibration(const std::string& path, const Calibration& calibration);
// Writes a MegaDepth calibration archive (.npz of float64 'extrinsics' 4x4, 'intrinsics' 3x3)
// with the project's npz writer, through a temporary file + rename.
void WriteMegaDepthCalibration(const std::string& path, const Calibration& calibration);

}  // namespace ness::pose_internal
