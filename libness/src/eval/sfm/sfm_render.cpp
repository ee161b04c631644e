// SPDX-License-Identifier: MIT
// The scene generator and ray caster of `ness make-benchmark sfm` (ness/eval/sfm_benchmark.hpp).
// World: metres, z up. A room (floor z = 0, walls at y = +4 and x = +-4, 3 m high) holds three
// boxes near the origin; every face is a rectangle O + a U + b V (a, b in [0, 1], U _|_ V) with
// its own photo crop as texture. Cameras look at the boxes from y < -1.5. Each output pixel
// averages 2 x 2 rays; each ray takes the nearest face and samples its texture trilinearly at the
// mip level of the ray's footprint, so no view aliases and every view sees the same surface.
#include <algorithm>
#include <cmath>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "ness/error.hpp"
#include "ness/eval/sfm_benchmark.hpp"

#include "base/util/check_options.hpp"

namespace ness {
namespace {

constexpr int kSupersample = 2;
constexpr double kTexelsPerMetre = 400;

struct Face {
  cv::Vec3d O, U, V;
  int texture = 0;
  double shade = 1;  // Lambertian factor of the scene's fixed light
};

// A texture and its mip levels (float BGR in [0, 1]; level l has 2^-l of the size).
struct MipTexture {
  std::vector<cv::Mat> levels;
};

MipTexture BuildMips(const cv::Mat& bgr8) {
  MipTexture t;
  cv::Mat level;
  bgr8.convertTo(level, CV_32FC3, 1.0 / 255);
  t.levels.push_back(level);
  while (std::min(level.cols, level.rows) >= 16) {
    cv::Mat half;
    cv::resize(level, half, cv::Size(level.cols / 2, level.rows / 2), 0, 0, cv::INTER_AREA);
    t.levels.push_back(half);
    level = half;
  }
  return t;
}

// Bilinear sample at (u, v) in level-0 pixel-edge coordinates, edges replicated.
cv::Vec3f Bilinear(const cv::Mat& img, double u, double v) {
  const double x = std::clamp(u - 0.5, 0.0, img.cols - 1.0);
  const double y = std::clamp(v - 0.5, 0.0, img.rows - 1.0);
  const int x0 = std::min(static_cast<int>(x), img.cols - 1);
  const int y0 = std::min(static_cast<int>(y), img.rows - 1);
  const int x1 = std::min(x0 + 1, img.cols - 1), y1 = std::min(y0 + 1, img.rows - 1);
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const cv::Vec3f a = img.at<cv::Vec3f>(y0, x0), b = img.at<cv::Vec3f>(y0, x1);
  const cv::Vec3f c = img.at<cv::Vec3f>(y1, x0), d = img.at<cv::Vec3f>(y1, x1);
  return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy;
}

// (u, v) in level-0 texels; rho: texels per ray spacing (the footprint).
cv::Vec3f Trilinear(const MipTexture& t, double u, double v, double rho) {
  const double level = std::clamp(std::log2(std::max(rho, 1e-9)), 0.0, t.levels.size() - 1.0);
  const int l0 = static_cast<int>(level);
  const int l1 = std::min(l0 + 1, static_cast<int>(t.levels.size()) - 1);
  const double f = level - l0;
  auto at = [&](int l) {
    const double s = static_cast<double>(t.levels[l].cols) / t.levels[0].cols;
    return Bilinear(t.levels[l], u * s, v * s);
  };
  const cv::Vec3f a = at(l0);
  return f > 0 ? a * static_cast<float>(1 - f) + at(l1) * static_cast<float>(f) : a;
}

struct Hit {
  double s = 1e300;  // ray parameter (distance along the unnormalised direction)
  int face = -1;
  double a = 0, b = 0;
};

// Face coordinates (a, b) of the ray C + s d on the face's plane; false when parallel/behind.
bool PlaneCoords(
    const Face& f, const cv::Vec3d& C, const cv::Vec3d& d, double* s, double* a, double* b) {
  const cv::Vec3d n = f.U.cross(f.V);
  const double den = n.dot(d);
  if (std::abs(den) < 1e-12) return false;
  *s = n.dot(f.O - C) / den;
  if (*s <= 1e-6) return false;
  const cv::Vec3d p = C + d * *s - f.O;
  *a = p.dot(f.U) / f.U.dot(f.U);
  *b = p.dot(f.V) / f.V.dot(f.V);
  return true;
}

class Scene {
 public:
  std::vector<Face> faces;
  std::vector<MipTexture> textures;
  cv::Vec3f sky{0.78f, 0.74f, 0.70f};

  cv::Vec3f Shade(const cv::Vec3d& C,
                  const cv::Vec3d& d,
                  const cv::Vec3d& dx,
                  const cv::Vec3d& dy) const {
    Hit hit;
    for (size_t i = 0; i < faces.size(); ++i) {
      double s, a, b;
      if (!PlaneCoords(faces[i], C, d, &s, &a, &b)) continue;
      if (a < 0 || a > 1 || b < 0 || b > 1 || s >= hit.s) continue;
      hit = {s, static_cast<int>(i), a, b};
    }
    if (hit.face < 0) return sky;
    const Face& f = faces[hit.face];
    const MipTexture& t = textures[f.texture];
    const double W = t.levels[0].cols, H = t.levels[0].rows;
    // Footprint: the texture coordinates of the neighbouring rays on the same plane.
    double rho = 1;
    double s, a, b;
    for (const cv::Vec3d& dd : {dx, dy}) {
      if (PlaneCoords(f, C, d + dd, &s, &a, &b)) {
        rho = std::max(rho, std::hypot((a - hit.a) * W, (b - hit.b) * H));
      } else {
        rho = 1e9;  // grazing: the coarsest level
      }
    }
    return Trilinear(t, hit.a * W, hit.b * H, rho) * static_cast<float>(f.shade);
  }
};

cv::Mat Crop(const cv::Mat& photo, double aspect, double want_width, std::mt19937& rng) {
  std::uniform_real_distribution<double> u01(0, 1);
  int w = static_cast<int>(std::min<double>(want_width, photo.cols));
  int h = static_cast<int>(std::round(w / aspect));
  if (h > photo.rows) {
    h = photo.rows;
    w = std::max(8, static_cast<int>(std::round(h * aspect)));
  }
  w = std::clamp(w, 8, photo.cols);
  h = std::clamp(h, 8, photo.rows);
  const int x = static_cast<int>(u01(rng) * (photo.cols - w));
  const int y = static_cast<int>(u01(rng) * (photo.rows - h));
  return photo(cv::Rect(x, y, w, h)).clone();
}

// World-to-camera rotation of a camera at C looking at `target` (COLMAP axes: x right, y down,
// z forward), rolled by `roll` radians about its axis.
cv::Matx33d LookAt(const cv::Vec3d& C, const cv::Vec3d& target, double roll) {
  cv::Vec3d f = target - C;
  f /= cv::norm(f);
  cv::Vec3d r = f.cross(cv::Vec3d(0, 0, 1));
  r /= cv::norm(r);
  cv::Vec3d dn = f.cross(r);
  const double c = std::cos(roll), s = std::sin(roll);
  const cv::Vec3d r2 = r * c + dn * s, d2 = dn * c - r * s;
  return cv::Matx33d(r2[0], r2[1], r2[2], d2[0], d2[1], d2[2], f[0], f[1], f[2]);
}

}  // namespace

bool SfmBenchmarkOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = "Invalid SfmBenchmarkOptions: " + m;
    return false;
  };
  if (num_scenes < 1) return fail("num_scenes = " + std::to_string(num_scenes) + ", need >= 1");
  if (num_views < 3 || num_views > 200)
    return fail("num_views = " + std::to_string(num_views) + ", need 3..200");
  if (width < 64 || height < 64 || width > 8192 || height > 8192)
    return fail("width x height = " + std::to_string(width) + " x " + std::to_string(height) +
                ", need 64..8192 each");
  if (!(focal_px > 0) || !std::isfinite(focal_px)) return fail("focal_px must be > 0");
  if (!(noise_sigma >= 0) || noise_sigma > 50) return fail("noise_sigma must be in [0, 50]");
  if (!(lighting >= 0 && lighting <= 0.6)) return fail("lighting must be in [0, 0.6]");
  return true;
}

SfmScene RenderSfmScene(const std::vector<cv::Mat>& photos,
                        const SfmBenchmarkOptions& o,
                        int index) {
  util::ThrowIfInvalid(o);
  if (photos.size() < 3) throw InvalidArgument("RenderSfmScene needs at least 3 photos");
  for (const auto& p : photos) {
    if (p.type() != CV_8UC3 || p.cols < 64 || p.rows < 64)
      throw InvalidArgument("RenderSfmScene: photos must be 8-bit BGR, at least 64 x 64");
  }
  std::seed_seq seq{o.seed, static_cast<uint32_t>(index), 0x5f3d2c1bu};
  std::mt19937 rng(seq);
  std::uniform_real_distribution<double> u01(0, 1);
  auto uni = [&](double lo, double hi) { return lo + (hi - lo) * u01(rng); };

  Scene scene;
  std::vector<int> order(photos.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::shuffle(order.begin(), order.end(), rng);
  size_t next_photo = 0;
  const cv::Vec3d light = cv::normalize(cv::Vec3d(uni(-0.6, 0.6), -0.8, 0.9));
  // outward: the face's normal points away from `ref` (boxes) or towards it (the room).
  auto add_face = [&](const cv::Vec3d& O,
                      const cv::Vec3d& U,
                      const cv::Vec3d& V,
                      const cv::Vec3d& ref,
                      bool outward) {
    // A photo used again is turned, mirrored and its channels permuted, so that no two faces
    // carry the same texture (repeated textures would make matching ambiguous).
    const size_t use = next_photo / order.size();
    const cv::Mat& source = photos[order[next_photo++ % order.size()]];
    cv::Mat photo;  // never an alias of `source`: the operations below write their output
    if (use == 0) {
      photo = source;
    } else {
      cv::rotate(source, photo, static_cast<int>(use % 3));  // 90 cw, 180, 90 ccw
      if (use % 2) cv::flip(photo, photo, 1);
      const int perms[3][3] = {{2, 0, 1}, {1, 2, 0}, {0, 2, 1}};
      std::vector<cv::Mat> ch(3), mixed(3);
      cv::split(photo, ch);
      for (int c = 0; c < 3; ++c) mixed[c] = ch[perms[(use - 1) % 3][c]];
      cv::merge(mixed, photo);
    }
    const double lu = cv::norm(U), lv = cv::norm(V);
    scene.textures.push_back(BuildMips(Crop(photo, lu / lv, lu * kTexelsPerMetre, rng)));
    Face f{O, U, V, static_cast<int>(scene.textures.size()) - 1, 1.0};
    cv::Vec3d n = cv::normalize(U.cross(V));
    const cv::Vec3d centre = O + U * 0.5 + V * 0.5;
    if ((outward ? 1 : -1) * n.dot(centre - ref) < 0) n = -n;
    f.shade = 0.6 + 0.4 * std::max(0.0, n.dot(light));
    scene.faces.push_back(f);
  };
  // Room: floor, back wall (y = 4), left and right walls; textures upright (V points down).
  const cv::Vec3d room_centre(0, 0, 1.5);
  add_face({-4, -5, 0}, {8, 0, 0}, {0, 9, 0}, room_centre, false);
  add_face({-4, 4, 3}, {8, 0, 0}, {0, 0, -3}, room_centre, false);
  add_face({-4, -5, 3}, {0, 9, 0}, {0, 0, -3}, room_centre, false);
  add_face({4, -5, 3}, {0, 9, 0}, {0, 0, -3}, room_centre, false);
  // Boxes: random size, position and yaw; five faces each (no bottom).
  const double box_x[3] = {-1.2, 0.1, 1.3};
  for (int k = 0; k < 3; ++k) {
    const double sx = uni(0.5, 1.0), sy = uni(0.5, 1.0), sz = uni(0.4, 1.1);
    const cv::Vec3d c(box_x[k] + uni(-0.2, 0.2), uni(-0.2, 1.4), 0);
    const double yaw = uni(-0.6, 0.6);
    const cv::Vec3d ex(std::cos(yaw) * sx, std::sin(yaw) * sx, 0);
    const cv::Vec3d ey(-std::sin(yaw) * sy, std::cos(yaw) * sy, 0);
    const cv::Vec3d ez(0, 0, sz);
    const cv::Vec3d o = c - ex * 0.5 - ey * 0.5;  // a bottom corner
    const cv::Vec3d mid = c + ez * 0.5;
    add_face(o + ez, ex, ey, mid, true);        // top
    add_face(o + ez, ex, -ez, mid, true);       // the side through o and o + ex
    add_face(o + ey + ez, ex, -ez, mid, true);  // the opposite side
    add_face(o + ez, ey, -ez, mid, true);       // the side through o and o + ey
    add_face(o + ex + ez, ey, -ez, mid, true);  // its opposite
  }

  SfmScene out;
  char name[32];
  std::snprintf(name, sizeof(name), "scene_%03d", index);
  out.name = name;
  const char* kinds[3] = {"orbit", "track", "zigzag"};
  out.path = kinds[index % 3];
  out.width = o.width;
  out.height = o.height;
  out.fx = out.fy = o.focal_px;
  out.cx = o.width / 2.0;
  out.cy = o.height / 2.0;
  const cv::Vec3d target(uni(-0.2, 0.2), uni(0.3, 0.7), uni(0.3, 0.6));
  const int n = o.num_views;
  const double radius = uni(3.6, 4.2), height = uni(1.3, 1.8);
  for (int i = 0; i < n; ++i) {
    const double s = n > 1 ? static_cast<double>(i) / (n - 1) : 0.5;  // 0..1 along the path
    cv::Vec3d C;
    cv::Vec3d look = target + cv::Vec3d(uni(-0.08, 0.08), uni(-0.08, 0.08), uni(-0.05, 0.05));
    if (out.path == "orbit") {
      const double angle = (-125 + 70 * s) * CV_PI / 180;
      C = cv::Vec3d(target[0] + radius * std::cos(angle),
                    target[1] + radius * std::sin(angle),
                    height + 0.25 * std::sin(2 * CV_PI * s));
    } else if (out.path == "track") {
      // Nearly collinear centres: a straight sideways track, 1 cm of jitter.
      C = cv::Vec3d(-1.6 + 3.2 * s, -3.0, height);
      C += cv::Vec3d(uni(-0.01, 0.01), uni(-0.01, 0.01), uni(-0.01, 0.01));
      look = cv::Vec3d(C[0] * 0.5, target[1], target[2]) + (look - target);
    } else {
      C = cv::Vec3d(-1.6 + 3.2 * s, i % 2 ? -2.6 : -3.3, height + (i % 2 ? 0.35 : -0.15));
    }
    SfmView v;
    std::snprintf(name, sizeof(name), "view_%03d.png", i);
    v.name = name;
    v.R = LookAt(C, look, uni(-0.08, 0.08));
    v.t = -(v.R * C);
    out.views.push_back(v);
  }

  // Rendering, one view at a time; rows in parallel (each row independent: deterministic).
  const int ss = kSupersample;
  for (int i = 0; i < n; ++i) {
    SfmView& v = out.views[i];
    const cv::Matx33d Rt = v.R.t();
    const cv::Vec3d C = -(Rt * v.t);
    const double gain = 1 + uni(-o.lighting, o.lighting);
    const double gamma = 1 + uni(-o.lighting, o.lighting) * 0.6;
    const cv::Vec3f cast(static_cast<float>(1 + uni(-o.lighting, o.lighting) / 3),
                         static_cast<float>(1 + uni(-o.lighting, o.lighting) / 3),
                         static_cast<float>(1 + uni(-o.lighting, o.lighting) / 3));
    cv::Mat img(o.height, o.width, CV_8UC3);
    const cv::Vec3d dx = Rt * cv::Vec3d(1.0 / (ss * out.fx), 0, 0);
    const cv::Vec3d dy = Rt * cv::Vec3d(0, 1.0 / (ss * out.fy), 0);
    cv::parallel_for_(cv::Range(0, o.height), [&](const cv::Range& rows) {
      for (int y = rows.start; y < rows.end; ++y) {
        for (int x = 0; x < o.width; ++x) {
          cv::Vec3f sum(0, 0, 0);
          for (int sy = 0; sy < ss; ++sy) {
            for (int sx = 0; sx < ss; ++sx) {
              const double px = x + (sx + 0.5) / ss, py = y + (sy + 0.5) / ss;
              const cv::Vec3d d = Rt * cv::Vec3d((px - out.cx) / out.fx, (py - out.cy) / out.fy, 1);
              sum += scene.Shade(C, d, dx, dy);
            }
          }
          sum *= 1.0f / (ss * ss);
          cv::Vec3b& p = img.at<cv::Vec3b>(y, x);
          for (int c = 0; c < 3; ++c) {
            const double lin = std::clamp(static_cast<double>(sum[c]) * gain * cast[c], 0.0, 1.0);
            p[c] = cv::saturate_cast<uchar>(255.0 * std::pow(lin, gamma));
          }
        }
      }
    });
    if (o.noise_sigma > 0) {
      cv::RNG cv_rng(static_cast<uint64>(o.seed) * 1000003u + static_cast<uint64>(index) * 1009u +
                     static_cast<uint64>(i));
      cv::Mat noise(img.size(), CV_16SC3), sum;
      cv_rng.fill(noise, cv::RNG::NORMAL, 0, o.noise_sigma);
      img.convertTo(sum, CV_16SC3);
      sum += noise;
      sum.convertTo(img, CV_8UC3);
    }
    v.image = img;
  }
  return out;
}

}  // namespace ness
