// SPDX-License-Identifier: MIT
// Internal: COLMAP text model reader and writer (colmap_text.hpp). Lines starting with '#' are
// comments; images.txt holds two lines per image (the pose line, then the 2D points line).
#include "libness/src/eval/sfm/colmap_text.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"

namespace ness::sfm {
namespace {

namespace fs = std::filesystem;

struct ModelInfo {
  const char* name;
  int id;
  int params;
};
constexpr ModelInfo kModels[] = {{"SIMPLE_PINHOLE", 0, 3},
                                 {"PINHOLE", 1, 4},
                                 {"SIMPLE_RADIAL", 2, 4},
                                 {"RADIAL", 3, 5},
                                 {"OPENCV", 4, 8},
                                 {"OPENCV_FISHEYE", 5, 8},
                                 {"FULL_OPENCV", 6, 12},
                                 {"FOV", 7, 5},
                                 {"SIMPLE_RADIAL_FISHEYE", 8, 4},
                                 {"RADIAL_FISHEYE", 9, 5},
                                 {"THIN_PRISM_FISHEYE", 10, 12}};

const ModelInfo* FindModel(const std::string& name) {
  for (const auto& m : kModels) {
    if (name == m.name) return &m;
  }
  return nullptr;
}

// Non-comment, non-empty lines with their 1-based line numbers. Keeps empty lines of images.txt
// when `keep_empty` (an image without observations has an empty second line).
std::vector<std::pair<int, std::string>> ReadLines(const std::string& path, bool keep_empty) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open COLMAP model file '" + path + "'");
  std::vector<std::pair<int, std::string>> lines;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!line.empty() && line[0] == '#') continue;
    if (line.find_first_not_of(" \t") == std::string::npos) {
      if (keep_empty) lines.emplace_back(n, "");
      continue;
    }
    lines.emplace_back(n, line);
  }
  return lines;
}

[[noreturn]] void Fail(const std::string& path, int line, const std::string& why) {
  throw IoError("'" + path + "' line " + std::to_string(line) + ": " + why);
}

}  // namespace

int CameraModelParamCount(const std::string& model) {
  const ModelInfo* m = FindModel(model);
  return m ? m->params : -1;
}

int CameraModelId(const std::string& model) {
  const ModelInfo* m = FindModel(model);
  return m ? m->id : -1;
}

cv::Matx33d TextImage::R() const {
  Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
  quat.normalize();
  const Eigen::Matrix3d m = quat.toRotationMatrix();
  cv::Matx33d out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out(r, c) = m(r, c);
  return out;
}

void RotationToQuaternion(const cv::Matx33d& R, double q[4]) {
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = R(r, c);
  Eigen::Quaterniond quat(m);
  quat.normalize();
  if (quat.w() < 0) quat.coeffs() *= -1;
  q[0] = quat.w();
  q[1] = quat.x();
  q[2] = quat.y();
  q[3] = quat.z();
}

TextModel ReadTextModel(const std::string& dir) {
  TextModel model;
  const std::string cameras = (fs::path(dir) / "cameras.txt").string();
  for (const auto& [n, line] : ReadLines(cameras, false)) {
    std::istringstream s(line);
    TextCamera c;
    if (!(s >> c.id >> c.model >> c.width >> c.height))
      Fail(cameras, n, "expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]");
    const int np = CameraModelParamCount(c.model);
    if (np < 0) Fail(cameras, n, "unknown camera model '" + c.model + "'");
    if (c.width < 1 || c.height < 1) Fail(cameras, n, "width and height must be >= 1");
    double v;
    while (s >> v) c.params.push_back(v);
    if (!s.eof()) Fail(cameras, n, "a camera parameter is not a number");
    if (static_cast<int>(c.params.size()) != np)
      Fail(cameras,
           n,
           c.model + " needs " + std::to_string(np) + " parameters, got " +
               std::to_string(c.params.size()));
    if (!model.cameras.emplace(c.id, c).second)
      Fail(cameras, n, "camera id " + std::to_string(c.id) + " repeated");
  }
  const std::string images = (fs::path(dir) / "images.txt").string();
  const auto lines = ReadLines(images, true);
  size_t i = 0;
  while (i < lines.size()) {
    const auto& [n, line] = lines[i];
    if (line.empty()) {  // blank lines between records
      ++i;
      continue;
    }
    std::istringstream s(line);
    TextImage im;
    if (!(s >> im.id >> im.q[0] >> im.q[1] >> im.q[2] >> im.q[3] >> im.t[0] >> im.t[1] >> im.t[2] >>
          im.camera_id))
      Fail(images, n, "expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
    std::getline(s >> std::ws, im.name);
    if (im.name.empty()) Fail(images, n, "missing image name");
    const double qn =
        std::sqrt(im.q[0] * im.q[0] + im.q[1] * im.q[1] + im.q[2] * im.q[2] + im.q[3] * im.q[3]);
    if (!(qn > 1e-9) || !std::isfinite(qn) || !std::isfinite(cv::norm(im.t)))
      Fail(images, n, "invalid pose (zero or non-finite quaternion / translation)");
    if (!model.cameras.count(im.camera_id))
      Fail(images, n, "camera id " + std::to_string(im.camera_id) + " not in cameras.txt");
    ++i;
    if (i < lines.size() && lines[i].first == n + 1) {  // the 2D points line
      std::istringstream p(lines[i].second);
      double x, y;
      long long id;
      while (p >> x >> y >> id) ++im.num_points2d;
      ++i;
    }
    if (!model.images.emplace(im.id, im).second)
      Fail(images, n, "image id " + std::to_string(im.id) + " repeated");
  }
  const std::string points = (fs::path(dir) / "points3D.txt").string();
  if (fs::exists(points)) {
    for (const auto& [n, line] : ReadLines(points, false)) {
      std::istringstream s(line);
      TextPoint p;
      int r, g, b;
      if (!(s >> p.id >> p.xyz[0] >> p.xyz[1] >> p.xyz[2] >> r >> g >> b >> p.error))
        Fail(points, n, "expected POINT3D_ID X Y Z R G B ERROR TRACK[]");
      long long image_id, point2d;
      while (s >> image_id >> point2d) ++p.track_length;
      model.points.push_back(p);
    }
  }
  return model;
}

void WriteTextModel(const std::string& dir, const TextModel& model) {
  fs::create_directories(dir);
  std::ostringstream c;
  c.precision(17);
  c << "# Camera list with one line of data per camera:\n"
       "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
    << "# Number of cameras: " << model.cameras.size() << "\n";
  for (const auto& [id, cam] : model.cameras) {
    c << id << ' ' << cam.model << ' ' << cam.width << ' ' << cam.height;
    for (double p : cam.params) c << ' ' << p;
    c << '\n';
  }
  io::WriteFileAtomic((fs::path(dir) / "cameras.txt").string(), c.str());
  std::ostringstream im;
  im.precision(17);
  im << "# Image list with two lines of data per image:\n"
        "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
        "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
     << "# Number of images: " << model.images.size() << "\n";
  for (const auto& [id, img] : model.images) {
    im << id << ' ' << img.q[0] << ' ' << img.q[1] << ' ' << img.q[2] << ' ' << img.q[3] << ' '
       << img.t[0] << ' ' << img.t[1] << ' ' << img.t[2] << ' ' << img.camera_id << ' ' << img.name
       << "\n\n";
  }
  io::WriteFileAtomic((fs::path(dir) / "images.txt").string(), im.str());
  std::ostringstream pt;
  pt.precision(17);
  pt << "# 3D point list with one line of data per point:\n"
        "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
     << "# Number of points: " << model.points.size() << "\n";
  for (const auto& p : model.points) {
    pt << p.id << ' ' << p.xyz[0] << ' ' << p.xyz[1] << ' ' << p.xyz[2] << " 0 0 0 " << p.error
       << '\n';
  }
  io::WriteFileAtomic((fs::path(dir) / "points3D.txt").string(), pt.str());
}

}  // namespace ness::sfm
