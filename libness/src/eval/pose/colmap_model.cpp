// SPDX-License-Identifier: MIT
// Internal: COLMAP binary model readers (see colmap_model.hpp). Layout (little endian):
// cameras.bin: u64 n; n x {u32 id, i32 model, u64 width, u64 height, f64 params[p(model)]};
// images.bin: u64 n; n x {u32 id, f64 q[4], f64 t[3], u32 camera_id, char name[] NUL-terminated,
// u64 m, m x {f64 x, f64 y, i64 point3D_id}}.
#include "libness/src/eval/pose/colmap_model.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "ness/error.hpp"

namespace ness::pose_internal {
namespace {

class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw IoError("cannot open COLMAP model file '" + path + "'");
    std::ostringstream s;
    s << in.rdbuf();
    b_ = s.str();
  }
  template <typename T>
  T Get() {
    Need(sizeof(T));
    T v;
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string CString() {
    const size_t end = b_.find('\0', pos_);
    if (end == std::string::npos) Fail("truncated image name");
    std::string s = b_.substr(pos_, end - pos_);
    pos_ = end + 1;
    return s;
  }
  void Skip(uint64_t n) {
    Need(n);
    pos_ += n;
  }
  bool AtEnd() const { return pos_ == b_.size(); }
  [[noreturn]] void Fail(const std::string& why) const {
    throw IoError("'" + path_ + "': " + why + " (byte " + std::to_string(pos_) + ")");
  }

 private:
  void Need(uint64_t n) const {
    if (n > b_.size() - pos_) Fail("file is truncated");
  }
  std::string path_, b_;
  size_t pos_ = 0;
};

int NumParams(int model) {
  static const int kParams[] = {3, 4, 4, 5, 8, 8, 12, 5, 4, 5, 12};
  return model >= 0 && model < 11 ? kParams[model] : -1;
}

}  // namespace

namespace {
// The records of a COLMAP binary model file: a count, then `count` records (read_one reads one);
// ids must be unique and nothing may follow the last record.
template <typename Record, typename ReadOne>
std::map<uint32_t, Record> ReadRecords(const std::string& path,
                                       const std::string& kind,
                                       const ReadOne& read_one) {
  Reader r(path);
  const uint64_t n = r.Get<uint64_t>();
  std::map<uint32_t, Record> out;
  for (uint64_t i = 0; i < n; ++i) {
    Record record = read_one(r);
    const uint32_t id = record.id;
    if (!out.emplace(id, std::move(record)).second) {
      r.Fail("duplicate " + kind + " id " + std::to_string(id));
    }
  }
  if (!r.AtEnd()) r.Fail("trailing bytes after " + std::to_string(n) + " " + kind + "s");
  return out;
}
}  // namespace

std::map<uint32_t, ColmapImage> ReadColmapImages(const std::string& path) {
  return ReadRecords<ColmapImage>(path, "image", [](Reader& r) {
    ColmapImage im;
    im.id = r.Get<uint32_t>();
    for (double& q : im.qvec) q = r.Get<double>();
    for (double& t : im.tvec) t = r.Get<double>();
    im.camera_id = r.Get<uint32_t>();
    im.name = r.CString();
    const uint64_t points = r.Get<uint64_t>();
    if (points > (1ull << 40)) r.Fail("implausible number of 2D points");
    r.Skip(points * 24);
    return im;
  });
}

std::map<uint32_t, ColmapCamera> ReadColmapCameras(const std::string& path) {
  return ReadRecords<ColmapCamera>(path, "camera", [](Reader& r) {
    ColmapCamera c;
    c.id = r.Get<uint32_t>();
    c.model = r.Get<int32_t>();
    c.width = r.Get<uint64_t>();
    c.height = r.Get<uint64_t>();
    const int p = NumParams(c.model);
    if (p < 0) r.Fail("unknown camera model " + std::to_string(c.model));
    for (int k = 0; k < p; ++k) c.params.push_back(r.Get<double>());
    return c;
  });
}

Calibration ColmapCalibration(const ColmapImage& im,
                              const ColmapCamera& cam,
                              const std::string& what) {
  Calibration c;
  const double qn = std::sqrt(im.qvec[0] * im.qvec[0] + im.qvec[1] * im.qvec[1] +
                              im.qvec[2] * im.qvec[2] + im.qvec[3] * im.qvec[3]);
  if (!(qn > 1e-12) || !std::isfinite(qn)) {
    throw IoError(what + ": image " + std::to_string(im.id) + " has an invalid quaternion");
  }
  const double w = im.qvec[0] / qn, x = im.qvec[1] / qn, y = im.qvec[2] / qn, z = im.qvec[3] / qn;
  c.R = cv::Matx33d(1 - 2 * y * y - 2 * z * z,
                    2 * x * y - 2 * w * z,
                    2 * z * x + 2 * w * y,
                    2 * x * y + 2 * w * z,
                    1 - 2 * x * x - 2 * z * z,
                    2 * y * z - 2 * w * x,
                    2 * z * x - 2 * w * y,
                    2 * y * z + 2 * w * x,
                    1 - 2 * x * x - 2 * y * y);
  c.t = cv::Vec3d(im.tvec[0], im.tvec[1], im.tvec[2]);
  const auto& p = cam.params;
  if (cam.model == 0) {
    c.K = cv::Matx33d(p[0], 0, p[1], 0, p[0], p[2], 0, 0, 1);
  } else if (cam.model == 1) {
    c.K = cv::Matx33d(p[0], 0, p[2], 0, p[1], p[3], 0, 0, 1);
  } else {
    throw IoError(what + ": camera " + std::to_string(cam.id) + " has model " +
                  std::to_string(cam.model) +
                  ", not SIMPLE_PINHOLE (0) or PINHOLE (1) as an undistorted model has");
  }
  return c;
}

}  // namespace ness::pose_internal
