// SPDX-License-Identifier: MIT
// Piecewise-planar two-view renderer for `ness make-benchmark pose` (see pose_benchmark.hpp).
// World frame = camera 0. Plane i is X(u, v) = O + s u U + s v V for texture pixel (u, v), so
// image pixel x ~ K [s R U | s R V | R O + t] (u, v, 1)^T: one homography per plane and camera.
#include "ness/eval/pose_benchmark.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "base/util/check_options.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

struct Plane {
  cv::Vec3d O, U, V;  // origin and unit in-plane axes (world = camera 0)
  double scale;       // metres per texture pixel
  int photo;
};

cv::Matx33d Rodrigues(const cv::Vec3d& w) {
  cv::Mat R;
  cv::Rodrigues(cv::Mat(w), R);
  return cv::Matx33d(R);
}

// Renders the planes for camera (K, R, t); nearest plane wins per pixel.
cv::Mat Render(const std::vector<Plane>& planes,
               const std::vector<cv::Mat>& photos,
               const cv::Matx33d& K,
               const cv::Matx33d& R,
               const cv::Vec3d& t,
               int w,
               int h) {
  cv::Mat out(h, w, CV_8UC3, cv::Scalar(90, 90, 90));
  cv::Mat depth(h, w, CV_64F, cv::Scalar(1e30));
  const cv::Matx33d K_inv = K.inv();
  for (const Plane& p : planes) {
    const cv::Mat& tex = photos[p.photo];
    const cv::Vec3d a = R * p.U * p.scale, b = R * p.V * p.scale, c = R * p.O + t;
    const cv::Matx33d H = K * cv::Matx33d(a[0], b[0], c[0], a[1], b[1], c[1], a[2], b[2], c[2]);
    cv::Mat warped, mask;
    cv::warpPerspective(tex, warped, cv::Mat(H), out.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    cv::warpPerspective(cv::Mat(tex.size(), CV_8U, cv::Scalar(255)),
                        mask,
                        cv::Mat(H),
                        out.size(),
                        cv::INTER_NEAREST,
                        cv::BORDER_CONSTANT);
    // Depth of the plane along each pixel ray: n . (z r) = d with r = K^-1 (x, y, 1).
    const cv::Vec3d n = R * p.U.cross(p.V);
    const double d = n.dot(c);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        if (!mask.at<uchar>(y, x)) continue;
        const cv::Vec3d r = K_inv * cv::Vec3d(x, y, 1.0);
        const double den = n.dot(r);
        if (std::abs(den) < 1e-12) continue;
        const double z = d / den;
        if (z <= 0.05 || z >= depth.at<double>(y, x)) continue;
        depth.at<double>(y, x) = z;
        out.at<cv::Vec3b>(y, x) = warped.at<cv::Vec3b>(y, x);
      }
    }
  }
  return out;
}

bool IsImageFile(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), ::tolower);
  return e == ".jpg" || e == ".jpeg" || e == ".png" || e == ".ppm" || e == ".bmp";
}

}  // namespace

bool PoseBenchmarkOptions::Check(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = std::string("Invalid PoseBenchmarkOptions: ") + m;
    return false;
  };
  if (num_pairs < 1) return fail("num_pairs >= 1");
  if (width < 64 || height < 64) return fail("width, height >= 64");
  if (!(focal_px > 0)) return fail("focal_px > 0");
  if (!(min_rotation_deg >= 0 && max_rotation_deg >= min_rotation_deg && max_rotation_deg < 60)) {
    return fail("0 <= min_rotation_deg <= max_rotation_deg < 60");
  }
  if (!(noise_sigma >= 0)) return fail("noise_sigma >= 0");
  return true;
}

RenderedPair RenderPosePair(const std::vector<cv::Mat>& photos,
                            const PoseBenchmarkOptions& o,
                            int index) {
  util::ThrowIfInvalid(o);
  if (photos.size() < 3) throw InvalidArgument("RenderPosePair needs at least 3 photos");
  std::seed_seq seq{o.seed, static_cast<unsigned>(index), 0x9e3779b9u};
  std::mt19937 rng(seq);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto uni = [&](double lo, double hi) { return lo + (hi - lo) * 0.5 * (1 + u(rng)); };
  const double w = o.width, h = o.height;
  const cv::Matx33d K(o.focal_px, 0, (w - 1) / 2, 0, o.focal_px, (h - 1) / 2, 0, 0, 1);

  // Three planes: a back wall, a floor-like slanted plane and a front panel, each facing
  // camera 0 (normal towards -z), with random tilts, depths and photos.
  std::vector<int> order(photos.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<Plane> planes;
  const double depths[3] = {uni(7.0, 9.0), uni(5.0, 6.5), uni(3.0, 4.0)};
  const double tilt_scale[3] = {0.35, 0.9, 0.4};
  for (int i = 0; i < 3; ++i) {
    const cv::Matx33d Rp =
        Rodrigues(cv::Vec3d(tilt_scale[i] * u(rng), tilt_scale[i] * u(rng), 0.3 * u(rng)));
    Plane p;
    p.U = Rp * cv::Vec3d(1, 0, 0);
    p.V = Rp * cv::Vec3d(0, 1, 0);
    p.photo = order[i % order.size()];
    const cv::Mat& tex = photos[p.photo];
    // Physical extent: the back wall covers the whole view, the others part of it.
    const double extent = i == 0 ? 3.0 : (i == 1 ? 1.4 : 0.8);
    const double half_w = extent * depths[i] * (w / 2) / o.focal_px;
    p.scale = 2 * half_w / tex.cols;
    const double half_h = p.scale * tex.rows / 2;
    cv::Vec3d centre(i == 0 ? 0.0 : uni(-0.6, 0.6) * depths[i] * (w / 2) / o.focal_px,
                     i == 0 ? 0.0 : uni(-0.5, 0.5) * depths[i] * (h / 2) / o.focal_px,
                     depths[i]);
    p.O = centre - p.U * half_w - p.V * half_h;
    planes.push_back(p);
  }
  // Camera 1: a rotation of random axis and angle, and a baseline of 0.4-1.0 m, mostly
  // sideways; then the rotation is corrected so that camera 1 still looks at the scene centre.
  const double angle = uni(o.min_rotation_deg, o.max_rotation_deg) * CV_PI / 180.0;
  cv::Vec3d axis(0.3 * u(rng), 1.0, 0.3 * u(rng));
  axis /= cv::norm(axis);
  if (u(rng) < 0) axis = -axis;
  const cv::Matx33d R = Rodrigues(axis * angle);
  // Choose the camera-1 centre C1 so that the scene centre (0, 0, ~6) stays near its optical
  // axis: x1 = R (X - C1) => t = -R C1.
  const cv::Vec3d target(0, 0, 0.5 * (depths[0] + depths[1]));
  const cv::Vec3d axis1_world = R.t() * cv::Vec3d(0, 0, 1);  // camera-1 viewing direction
  const double dist = cv::norm(target);
  cv::Vec3d C1 = target - axis1_world * dist;
  C1 += cv::Vec3d(0.2 * u(rng), 0.1 * u(rng), 0.2 * u(rng));
  const double baseline = cv::norm(C1);
  if (baseline < 0.2) C1 += cv::Vec3d(0.3, 0, 0);
  const cv::Vec3d t = -(R * C1);

  RenderedPair out;
  out.image0 = Render(planes, photos, K, cv::Matx33d::eye(), cv::Vec3d(0, 0, 0), o.width, o.height);
  out.image1 = Render(planes, photos, K, R, t, o.width, o.height);
  if (o.noise_sigma > 0) {
    cv::RNG cv_rng(static_cast<uint64>(o.seed) * 1000003u + static_cast<uint64>(index));
    for (cv::Mat* img : {&out.image0, &out.image1}) {
      cv::Mat noise(img->size(), CV_16SC3);
      cv_rng.fill(noise, cv::RNG::NORMAL, 0, o.noise_sigma);
      cv::Mat sum;
      img->convertTo(sum, CV_16SC3);
      sum += noise;
      sum.convertTo(*img, CV_8UC3);
    }
  }
  out.pair.K0 = K;
  out.pair.K1 = K;
  out.pair.T_0to1.R = R;
  out.pair.T_0to1.t = t;
  return out;
}

int MakePoseBenchmark(const std::string& photos_dir,
                      const std::string& output_dir,
                      const PoseBenchmarkOptions& options) {
  util::ThrowIfInvalid(options);
  if (!fs::is_directory(photos_dir))
    throw IoError("photo folder '" + photos_dir + "' does not exist");
  std::map<std::string, std::string> per_group;  // top-level entry -> first image in name order
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(
           photos_dir, fs::directory_options::follow_directory_symlink)) {
    if (e.is_regular_file() && IsImageFile(e.path())) files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    const std::string group = fs::relative(f, photos_dir).begin()->string();
    per_group.emplace(group, f);
  }
  std::vector<cv::Mat> photos;
  for (const auto& [group, f] : per_group) {
    cv::Mat img = cv::imread(f, cv::IMREAD_COLOR);
    if (img.empty() || img.cols < 64 || img.rows < 64) continue;
    // Cap the texture size (speed); keep the aspect ratio.
    const double s = std::min(1.0, 1600.0 / std::max(img.cols, img.rows));
    if (s < 1) cv::resize(img, img, cv::Size(), s, s, cv::INTER_AREA);
    photos.push_back(img);
  }
  if (photos.size() < 3) {
    throw IoError("photo folder '" + photos_dir +
                  "' holds fewer than 3 readable photos (run scripts/fetch_photos.sh)");
  }
  fs::create_directories(fs::path(output_dir) / "images");
  std::vector<PosePair> pairs;
  for (int i = 0; i < options.num_pairs; ++i) {
    RenderedPair r = RenderPosePair(photos, options, i);
    char name[64];
    std::snprintf(name, sizeof(name), "images/%04d_0.png", i);
    r.pair.image0 = name;
    std::snprintf(name, sizeof(name), "images/%04d_1.png", i);
    r.pair.image1 = name;
    for (const auto& [img, rel] :
         {std::make_pair(&r.image0, r.pair.image0), std::make_pair(&r.image1, r.pair.image1)}) {
      const std::string path = (fs::path(output_dir) / rel).string();
      std::vector<uint8_t> png;
      if (!cv::imencode(".png", *img, png)) throw IoError("cannot encode '" + path + "'");
      io::WriteFileAtomic(path, png);
    }
    pairs.push_back(r.pair);
  }
  WritePosePairsText((fs::path(output_dir) / "pairs.txt").string(), pairs);
  return static_cast<int>(pairs.size());
}

}  // namespace ness
