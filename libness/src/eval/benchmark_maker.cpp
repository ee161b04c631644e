// SPDX-License-Identifier: MIT
// Synthetic HPatches-layout benchmark (ness/eval/benchmark_maker.hpp). Randomness comes from a
// mt19937 seeded per sequence with (seed, sequence index), turned into numbers by our own
// formulas (not std:: distributions, whose output differs between standard libraries).
#include "ness/eval/benchmark_maker.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "ness/error.hpp"
#include "ness/eval/eval_result.hpp"
#include "ness/eval/hpatches.hpp"

#include "base/io/atomic_file.hpp"
#include "base/util/check_options.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

class Rand {
 public:
  Rand(uint32_t seed, uint32_t stream) : rng_(seed * 2654435761u + stream * 40503u + 1u) {}
  double Uniform(double lo, double hi) { return lo + (hi - lo) * (rng_() / 4294967296.0); }
  double Sign() { return rng_() & 1u ? 1.0 : -1.0; }
  double Normal() {  // Box-Muller
    const double u1 = (rng_() + 1.0) / 4294967297.0, u2 = rng_() / 4294967296.0;
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
  }

 private:
  std::mt19937 rng_;
};

// Similarity (rotation, scale) about the image centre, a shift, then a perspective corner
// jitter: all as fractions of the image size, scaled by `strength` in [0, 1].
cv::Matx33d RandomHomography(Rand& r, int w, int h, double strength, bool viewpoint) {
  const double s = std::min(w, h);
  const double rot = viewpoint ? r.Uniform(-1, 1) * 25.0 * strength * M_PI / 180 : 0.0;
  const double scale =
      viewpoint ? std::exp(r.Uniform(-1, 1) * 0.35 * strength) : std::exp(r.Uniform(-1, 1) * 0.03);
  const double jitter = viewpoint ? 0.12 * strength : 0.015;
  const double shift = viewpoint ? 0.08 * strength : 0.01;
  const cv::Point2f c(w / 2.0f, h / 2.0f);
  std::vector<cv::Point2f> src = {{0, 0}, {w - 1.f, 0}, {w - 1.f, h - 1.f}, {0, h - 1.f}}, dst;
  const double tx = r.Uniform(-1, 1) * shift * s, ty = r.Uniform(-1, 1) * shift * s;
  for (const auto& p : src) {
    const double x = p.x - c.x, y = p.y - c.y;
    const double xr = scale * (std::cos(rot) * x - std::sin(rot) * y);
    const double yr = scale * (std::sin(rot) * x + std::cos(rot) * y);
    dst.emplace_back(static_cast<float>(c.x + xr + tx + r.Uniform(-1, 1) * jitter * s),
                     static_cast<float>(c.y + yr + ty + r.Uniform(-1, 1) * jitter * s));
  }
  cv::Mat m = cv::getPerspectiveTransform(src, dst);
  return cv::Matx33d(m.ptr<double>());
}

// Strong photometric change of growing strength: gamma, gain, colour cast, a linear shading
// ramp and Gaussian noise.
cv::Mat Photometric(const cv::Mat& bgr, Rand& r, double strength) {
  cv::Mat f;
  bgr.convertTo(f, CV_32FC3, 1.0 / 255);
  const double gamma = std::exp(r.Sign() * (0.3 + 0.5 * strength) + 0.1 * r.Normal());
  const double gain = std::exp(r.Sign() * 0.6 * strength);
  const cv::Vec3f cast(static_cast<float>(1 + 0.15 * strength * r.Uniform(-1, 1)),
                       static_cast<float>(1 + 0.15 * strength * r.Uniform(-1, 1)),
                       static_cast<float>(1 + 0.15 * strength * r.Uniform(-1, 1)));
  const double angle = r.Uniform(0, 2 * M_PI), ramp = 0.6 * strength;
  const double noise = 0.01 + 0.01 * strength;
  Rand nr(static_cast<uint32_t>(gamma * 1e6), 7u);
  for (int y = 0; y < f.rows; ++y) {
    auto* row = f.ptr<cv::Vec3f>(y);
    for (int x = 0; x < f.cols; ++x) {
      const double u =
          ((x - f.cols / 2.0) * std::cos(angle) + (y - f.rows / 2.0) * std::sin(angle)) /
          std::max(f.cols, f.rows);
      const double shade = std::exp(ramp * 2 * u);
      for (int c = 0; c < 3; ++c) {
        double v = std::pow(std::max(0.f, row[x][c]), gamma) * gain * cast[c] * shade;
        v += noise * nr.Normal();
        row[x][c] = static_cast<float>(std::clamp(v, 0.0, 1.0));
      }
    }
  }
  cv::Mat out;
  f.convertTo(out, CV_8UC3, 255);
  return out;
}

}  // namespace

bool HomographyBenchmarkOptions::Check(std::string* error) const {
  std::ostringstream msg;
  if (width < 32 || height < 32) {
    msg << "Invalid HomographyBenchmarkOptions size " << width << "x" << height
        << ". Violated constraint: width, height >= 32";
  } else if (num_sequences < 0) {
    msg << "Invalid HomographyBenchmarkOptions::num_sequences = " << num_sequences
        << ". Violated constraint: >= 0";
  } else if (kinds != "alternate" && kinds != "both") {
    msg << "Invalid HomographyBenchmarkOptions::kinds = '" << kinds << "'. Valid: alternate, both";
  }
  if (msg.str().empty()) return true;
  if (error) *error = msg.str();
  return false;
}

BenchmarkSummary MakeHomographyBenchmark(const std::string& photo_dir,
                                         const std::string& out_dir,
                                         const HomographyBenchmarkOptions& opt) {
  util::ThrowIfInvalid(opt);
  std::error_code ec;
  if (!fs::is_directory(photo_dir, ec)) throw IoError(photo_dir + ": not a directory");
  std::vector<fs::path> photos;
  for (const auto& e : fs::directory_iterator(photo_dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (e.is_regular_file() && (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".ppm"))
      photos.push_back(e.path());
  }
  std::sort(photos.begin(), photos.end());
  if (photos.empty()) throw InvalidArgument(photo_dir + ": no photos (*.jpg, *.png, *.ppm)");
  if (opt.num_sequences > 0 && static_cast<int>(photos.size()) > opt.num_sequences)
    photos.resize(opt.num_sequences);
  fs::create_directories(out_dir, ec);
  if (ec) throw IoError(out_dir + ": cannot create directory");
  const int w = opt.width, h = opt.height;
  BenchmarkSummary summary;
  std::vector<HomographyPair> pairs;
  nlohmann::json meta;
  meta["seed"] = opt.seed;
  meta["width"] = w;
  meta["height"] = h;
  meta["kinds"] = opt.kinds;
  uint32_t stream = 0;
  for (size_t k = 0; k < photos.size(); ++k) {
    cv::Mat photo = cv::imread(photos[k].string(), cv::IMREAD_COLOR);
    if (photo.empty()) throw IoError(photos[k].string() + ": cannot read photo");
    // Cover a canvas 1.6x the output size, so warped views find real content at their borders.
    const int cw = static_cast<int>(w * 1.6), ch = static_cast<int>(h * 1.6);
    const double cover =
        std::max(static_cast<double>(cw) / photo.cols, static_cast<double>(ch) / photo.rows);
    cv::Mat canvas;
    cv::resize(
        photo, canvas, cv::Size(), cover, cover, cover < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
    // Image 1 = the centre w x h window of the canvas: canvas -> image-1 is a translation.
    const cv::Matx33d to1(1, 0, -(canvas.cols - w) / 2.0, 0, 1, -(canvas.rows - h) / 2.0, 0, 0, 1);
    std::string stem = photos[k].stem().string();
    for (auto& c : stem)
      if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
    std::vector<bool> kinds;  // true = viewpoint
    if (opt.kinds == "both") {
      kinds = {true, false};
    } else {
      kinds = {k % 2 == 0};
    }
    for (bool viewpoint : kinds) {
      Rand r(opt.seed, stream++);
      const std::string seq = (viewpoint ? "v_" : "i_") + stem;
      const fs::path dir = fs::path(out_dir) / seq;
      fs::create_directories(dir, ec);
      cv::Mat img1;
      cv::warpPerspective(
          canvas, img1, cv::Mat(to1), cv::Size(w, h), cv::INTER_LINEAR, cv::BORDER_REFLECT101);
      if (!cv::imwrite((dir / "1.ppm").string(), img1))
        throw IoError((dir / "1.ppm").string() + ": cannot write");
      for (int j = 2; j <= 6; ++j) {
        const double strength = (j - 1) / 5.0;
        const cv::Matx33d h1j = RandomHomography(r, w, h, strength, viewpoint);
        cv::Mat img;
        cv::warpPerspective(canvas,
                            img,
                            cv::Mat(h1j * to1),
                            cv::Size(w, h),
                            cv::INTER_LINEAR,
                            cv::BORDER_REFLECT101);
        if (!viewpoint) img = Photometric(img, r, strength);
        const fs::path ip = dir / (std::to_string(j) + ".ppm");
        if (!cv::imwrite(ip.string(), img)) throw IoError(ip.string() + ": cannot write");
        const fs::path hp = dir / ("H_1_" + std::to_string(j));
        WriteHomographyFile(hp.string(), h1j);
        pairs.push_back({seq, (dir / "1.ppm").string(), ip.string(), hp.string(), !viewpoint});
      }
      summary.sequences.push_back(seq);
      meta["sequences"].push_back({{"name", seq}, {"photo", photos[k].filename().string()}});
    }
  }
  summary.num_pairs = static_cast<int>(pairs.size());
  WriteHomographyPairList((fs::path(out_dir) / "pairs.csv").string(), out_dir, pairs);
  io::WriteFileAtomic((fs::path(out_dir) / "benchmark.json").string(), meta.dump(2) + "\n");
  return summary;
}

}  // namespace ness
