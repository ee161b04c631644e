// SPDX-License-Identifier: MIT
// Internal: calibration readers of the pose datasets (see calibration_io.hpp).
#include "libness/src/eval/pose/calibration_io.hpp"

#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "libness/src/eval/numbers_text.hpp"
#include "libness/src/io/contained_read.hpp"
#include "libness/src/io/hdf5_handle.hpp"
#include "libness/src/io/npy.hpp"
#include "libness/src/io/npz.hpp"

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
  std::vector<double> out(count);
  {
    const io::Hdf5ErrorsSilenced quiet;  // errors are reported through IoError
    const io::Hdf5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
    if (!file.valid()) throw IoError("'" + path + "': cannot open HDF5 file");
    const io::Hdf5Handle ds(H5Dopen2(file.get(), dataset.c_str(), H5P_DEFAULT));
    if (!ds.valid()) throw IoError("'" + path + "': no dataset '" + dataset + "'");
    const io::Hdf5Handle space(H5Dget_space(ds.get()));
    const hssize_t n = H5Sget_simple_extent_npoints(space.get());
    if (n != static_cast<hssize_t>(count)) {
      throw IoError("'" + path + "': dataset '" + dataset + "' has " + std::to_string(n) +
                    " elements, expected " + std::to_string(count));
    }
    if (H5Dread(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0) {
      throw IoError("'" + path + "': cannot read dataset '" + dataset + "' as numbers");
    }
  }
  for (double v : out) {
    if (!std::isfinite(v)) throw IoError("'" + path + "': dataset '" + dataset + "' is not finite");
  }
  return out;
}

Calibration ReadImcPtCalibration(const std::string& path) {
  // libhdf5 can crash on a damaged file (docs/reliability.md, Fuzzing): the reads run in a child
  // process first, whose crash is an error naming the file.
  io::CheckReadInChild(path, "IMC-PT calibration", [&] { ParseImcPtCalibration(path); });
  return ParseImcPtCalibration(path);
}

Calibration ParseImcPtCalibration(const std::string& path) {
  Calibration c;
  c.R = ToMatx33(ReadH5Doubles(path, "R", 9), 0, 3);
  const auto T = ReadH5Doubles(path, "T", 3);
  c.t = cv::Vec3d(T[0], T[1], T[2]);
  c.K = ToMatx33(ReadH5Doubles(path, "K", 9), 0, 3);
  return c;
}

Calibration ReadMegaDepthCalibration(const std::string& path) {
  std::map<std::string, io::DecodedNpyArray> dict;
  const bool npz = path.size() > 4 && path.compare(path.size() - 4, 4, ".npz") == 0;
  if (npz) {
    for (const auto& [name, bytes] : io::ReadNpzEntries(path)) {
      if (name != "extrinsics" && name != "intrinsics") continue;
      io::NpyContent c = io::ParseNpy(bytes, "'" + path + "' entry '" + name + "'");
      if (c.is_object || c.array.data.empty()) {
        throw IoError("'" + path + "': entry '" + name + "' is not a numeric array");
      }
      dict[name] = std::move(c.array);
    }
  } else {
    dict = io::ReadNpyPickledDict(path);
  }
  const char* container = npz ? "the archive" : "the dict";
  const auto ext = dict.find("extrinsics");
  const auto intr = dict.find("intrinsics");
  if (ext == dict.end() || intr == dict.end()) {
    throw IoError("'" + path + "': " + container + " lacks 'extrinsics' or 'intrinsics'");
  }
  const size_t ne = ext->second.data.size();
  if (ne != 16 && ne != 12) throw IoError("'" + path + "': 'extrinsics' is not 4x4 or 3x4");
  if (intr->second.data.size() != 9) throw IoError("'" + path + "': 'intrinsics' is not 3x3");
  for (const auto* a : {&ext->second, &intr->second}) {
    for (double v : a->data) {
      if (!std::isfinite(v)) throw IoError("'" + path + "': calibration is not finite");
    }
  }
  Calibration c;
  c.R = ToMatx33(ext->second.data, 0, 4);
  c.t = cv::Vec3d(ext->second.data[3], ext->second.data[7], ext->second.data[11]);
  c.K = ToMatx33(intr->second.data, 0, 3);
  return c;
}

std::vector<double> ReadMatrixText(const std::string& path, int rows, int cols) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open '" + path + "'");
  std::vector<double> out = eval_internal::ReadNumbersText(in, path, false);
  if (out.size() != static_cast<size_t>(rows * cols)) {
    throw IoError("'" + path + "': expected a " + std::to_string(rows) + "x" +
                  std::to_string(cols) + " matrix, found " + std::to_string(out.size()) +
                  " numbers");
  }
  return out;
}

// Writes every dataset into `file`; false on the first failure.
bool WriteH5Datasets(const io::Hdf5Handle& file, const std::vector<H5Dataset>& datasets) {
  for (const H5Dataset& d : datasets) {
    std::vector<hsize_t> dims(d.shape.begin(), d.shape.end());
    const io::Hdf5Handle space(
        H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
    const io::Hdf5Handle set(H5Dcreate2(file.get(),
                                        d.name.c_str(),
                                        H5T_IEEE_F64LE,
                                        space.get(),
                                        H5P_DEFAULT,
                                        H5P_DEFAULT,
                                        H5P_DEFAULT));
    if (!space.valid() || !set.valid() ||
        H5Dwrite(set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, d.values.data()) <
            0) {
      return false;
    }
  }
  return true;
}

void WriteH5Doubles(const std::string& path, const std::vector<H5Dataset>& datasets) {
  io::CreateParentDirectories(path);
  const std::string tmp = io::TempPathFor(path);
  bool ok = false;
  {
    const io::Hdf5ErrorsSilenced quiet;
    io::Hdf5Handle file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
    if (file.valid()) {
      ok = WriteH5Datasets(file, datasets);
      ok = file.Close() >= 0 && ok;
    }
  }
  if (!ok) {
    std::remove(tmp.c_str());
    throw IoError("cannot write HDF5 file '" + path + "'");
  }
  io::RenameFile(tmp, path);
}

void WriteImcPtCalibration(const std::string& path, const Calibration& c) {
  WriteH5Doubles(path,
                 {{"R", {3, 3}, std::vector<double>(c.R.val, c.R.val + 9)},
                  {"T", {3}, {c.t[0], c.t[1], c.t[2]}},
                  {"K", {3, 3}, std::vector<double>(c.K.val, c.K.val + 9)}});
}

void WriteMegaDepthCalibration(const std::string& path, const Calibration& c) {
  std::vector<double> ext(16, 0.0);
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) ext[4 * r + k] = c.R(r, k);
    ext[4 * r + 3] = c.t[r];
  }
  ext[15] = 1.0;
  io::CreateParentDirectories(path);
  io::WriteFileAtomic(
      path,
      io::EncodeNpz(
          {io::MakeDoubleArray("extrinsics", {4, 4}, ext),
           io::MakeDoubleArray("intrinsics", {3, 3}, std::vector<double>(c.K.val, c.K.val + 9))}));
}

}  // namespace ness::pose_internal
