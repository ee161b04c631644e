// SPDX-License-Identifier: MIT
// Internal: calibration readers of the pose datasets (see calibration_io.hpp).
#include "libness/src/pose/calibration_io.hpp"

#include <hdf5.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "ness/error.hpp"

#include "libness/src/pose/npy_reader.hpp"

namespace ness::pose_internal {
namespace {

cv::Matx33d ToMatx33(const std::vector<double>& v, size_t offset, size_t stride) {
  cv::Matx33d m;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = v[offset + r * stride + c];
  }
  return m;
}

}  // namespace

std::vector<double> ReadH5Doubles(const std::string& path,
                                  const std::string& dataset,
                                  size_t count) {
  H5E_auto2_t old_func;
  void* old_data;
  H5Eget_auto2(H5E_DEFAULT, &old_func, &old_data);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported through IoError
  std::vector<double> out(count);
  std::string error;
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) {
    error = "cannot open HDF5 file";
  } else {
    const hid_t ds = H5Dopen2(file, dataset.c_str(), H5P_DEFAULT);
    if (ds < 0) {
      error = "no dataset '" + dataset + "'";
    } else {
      const hid_t space = H5Dget_space(ds);
      const hssize_t n = H5Sget_simple_extent_npoints(space);
      if (n != static_cast<hssize_t>(count)) {
        error = "dataset '" + dataset + "' has " + std::to_string(n) + " elements, expected " +
                std::to_string(count);
      } else if (H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0) {
        error = "cannot read dataset '" + dataset + "' as numbers";
      }
      H5Sclose(space);
      H5Dclose(ds);
    }
    H5Fclose(file);
  }
  H5Eset_auto2(H5E_DEFAULT, old_func, old_data);
  if (!error.empty()) throw IoError("'" + path + "': " + error);
  for (double v : out) {
    if (!std::isfinite(v)) throw IoError("'" + path + "': dataset '" + dataset + "' is not finite");
  }
  return out;
}

Calibration ReadImcPtCalibration(const std::string& path) {
  Calibration c;
  c.R = ToMatx33(ReadH5Doubles(path, "R", 9), 0, 3);
  const auto T = ReadH5Doubles(path, "T", 3);
  c.t = cv::Vec3d(T[0], T[1], T[2]);
  c.K = ToMatx33(ReadH5Doubles(path, "K", 9), 0, 3);
  return c;
}

Calibration ReadMegaDepthCalibration(const std::string& path) {
  const auto dict = ReadNpyPickledDict(path);
  const auto ext = dict.find("extrinsics");
  const auto intr = dict.find("intrinsics");
  if (ext == dict.end() || intr == dict.end()) {
    throw IoError("'" + path + "': the dict lacks 'extrinsics' or 'intrinsics'");
  }
  const size_t ne = ext->second.data.size();
  if (ne != 16 && ne != 12) throw IoError("'" + path + "': 'extrinsics' is not 4x4 or 3x4");
  if (intr->second.data.size() != 9) throw IoError("'" + path + "': 'intrinsics' is not 3x3");
  Calibration c;
  c.R = ToMatx33(ext->second.data, 0, 4);
  c.t = cv::Vec3d(ext->second.data[3], ext->second.data[7], ext->second.data[11]);
  c.K = ToMatx33(intr->second.data, 0, 3);
  return c;
}

std::vector<double> ReadMatrixText(const std::string& path, int rows, int cols) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open '" + path + "'");
  std::vector<double> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream s(line);
    std::string tok;
    while (s >> tok) {
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str() || *end != '\0') {
        throw IoError(path + ":" + std::to_string(line_no) + ": '" + tok + "' is not a number");
      }
      out.push_back(v);
    }
  }
  if (out.size() != static_cast<size_t>(rows * cols)) {
    throw IoError("'" + path + "': expected a " + std::to_string(rows) + "x" +
                  std::to_string(cols) + " matrix, found " + std::to_string(out.size()) +
                  " numbers");
  }
  return out;
}

}  // namespace ness::pose_internal
