// SPDX-License-Identifier: MIT
// StabilityScorer on the host launcher: validates inputs, draws homographies, builds the tables
// and runs host::StabilityLauncher. Also the grey conversion and the keypoint annotation helper.
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

#include "ness/error.hpp"
#include "ness/stability.hpp"

#include "base/util/check_options.hpp"
#include "host/launch/stability.hpp"

namespace ness {

namespace {

class StabilityScorerImpl : public StabilityScorer {
 public:
  StabilityScorerImpl(const StabilityOptions& options, const DeviceOptions& device)
      : options_(options),
        sampler_(options),
        runtime_(host::Runtime::Create(device)),
        launcher_(*runtime_, Geometry(options)) {}

  StabilityResult Compute(const cv::Mat& gray, const std::vector<cv::Point>& pixels) override {
    return ComputeBatch({gray}, {pixels}, sampler_.Sample()).front();
  }
  StabilityResult Compute(const cv::Mat& gray,
                          const std::vector<cv::Point>& pixels,
                          const std::vector<Homography>& homographies) override {
    return ComputeBatch({gray}, {pixels}, homographies).front();
  }
  std::vector<StabilityResult> ComputeBatch(
      const std::vector<cv::Mat>& grays,
      const std::vector<std::vector<cv::Point>>& pixels) override {
    return ComputeBatch(grays, pixels, sampler_.Sample());
  }
  std::vector<StabilityResult> ComputeBatch(const std::vector<cv::Mat>& grays,
                                            const std::vector<std::vector<cv::Point>>& pixels,
                                            const std::vector<Homography>& homographies) override {
    if (grays.size() != pixels.size())
      throw InvalidArgument("StabilityScorer: " + std::to_string(grays.size()) + " images but " +
                            std::to_string(pixels.size()) + " keypoint lists");
    std::vector<host::StabilityKeypoint> keys;
    for (size_t i = 0; i < grays.size(); ++i) {
      if (grays[i].type() != CV_32FC1 || grays[i].empty())
        throw InvalidArgument("StabilityScorer: image " + std::to_string(i) +
                              " must be a non-empty CV_32FC1 grey image in [0, 1]");
      for (const auto& px : pixels[i]) keys.push_back({static_cast<int>(i), px.x, px.y});
    }
    last_homographies_ = homographies;
    const auto tables =
        host::BuildStabilityTables(homographies, Geometry(options_), options_.repeat_epsilon);
    const auto out = launcher_.Run(grays, keys, tables, &timer_);
    std::vector<StabilityResult> results(grays.size());
    size_t at = 0;
    for (size_t i = 0; i < grays.size(); ++i) {
      const size_t count = pixels[i].size();
      results[i].lambda.assign(out.lambda.begin() + at, out.lambda.begin() + at + count);
      results[i].repeatability.assign(out.repeatability.begin() + at,
                                      out.repeatability.begin() + at + count);
      at += count;
    }
    return results;
  }

  const std::vector<Homography>& last_homographies() const override { return last_homographies_; }
  std::string TimingReport() override { return timer_.Report(); }
  const StabilityOptions& options() const override { return options_; }
  const DeviceInfo& device() const override { return runtime_->info(); }

 private:
  static host::StabilityGeometry Geometry(const StabilityOptions& o) {
    return {o.nms_size, o.border, o.scaled_patch_size()};
  }

  StabilityOptions options_;
  HomographySampler sampler_;
  std::shared_ptr<host::Runtime> runtime_;
  host::StabilityLauncher launcher_;
  host::KernelTimer timer_;
  std::vector<Homography> last_homographies_;
};

}  // namespace

std::unique_ptr<StabilityScorer> StabilityScorer::Create(const StabilityOptions& options,
                                                         const DeviceOptions& device) {
  util::ThrowIfInvalid(options);
  util::ThrowIfInvalid(device);
  return std::make_unique<StabilityScorerImpl>(options, device);
}

cv::Mat ToGrayFloat(const cv::Mat& image) {
  if (image.empty()) throw InvalidArgument("ToGrayFloat: empty image");
  const int depth = image.depth();
  const int channels = image.channels();
  if (depth != CV_8U && depth != CV_16U && depth != CV_32F)
    throw InvalidArgument("ToGrayFloat: image depth must be CV_8U, CV_16U or CV_32F");
  if (channels != 1 && channels != 3 && channels != 4)
    throw InvalidArgument("ToGrayFloat: image must have 1, 3 or 4 channels, has " +
                          std::to_string(channels));
  const double scale = depth == CV_8U ? 1.0 / 255 : depth == CV_16U ? 1.0 / 65535 : 1.0;
  cv::Mat f;
  image.convertTo(f, CV_MAKETYPE(CV_32F, channels), scale);
  if (channels == 1) return f;
  // 0.299 R + 0.587 G + 0.114 B on BGR(A) channels, explicitly (cvtColor rounds its weights).
  cv::Mat gray(f.rows, f.cols, CV_32FC1);
  for (int r = 0; r < f.rows; ++r) {
    const float* src = f.ptr<float>(r);
    float* dst = gray.ptr<float>(r);
    for (int c = 0; c < f.cols; ++c) {
      const float* px = src + (size_t)c * channels;
      dst[c] = 0.114f * px[0] + 0.587f * px[1] + 0.299f * px[2];
    }
  }
  return gray;
}

cv::Point KeypointPixel(const Keypoint& keypoint, int width, int height) {
  const auto clamp = [](float v, int size) {
    if (!std::isfinite(v)) return 0;
    return std::clamp(static_cast<int>(std::floor(v)), 0, size - 1);
  };
  return {clamp(keypoint.x, width), clamp(keypoint.y, height)};
}

std::vector<float> AnnotateStability(StabilityScorer& scorer,
                                     const cv::Mat& image,
                                     std::vector<Keypoint>* keypoints,
                                     const std::vector<Homography>* homographies) {
  if (keypoints == nullptr) throw InvalidArgument("AnnotateStability: keypoints is null");
  const cv::Mat gray = ToGrayFloat(image);
  std::vector<cv::Point> pixels;
  pixels.reserve(keypoints->size());
  for (const auto& k : *keypoints) pixels.push_back(KeypointPixel(k, gray.cols, gray.rows));
  const StabilityResult result =
      homographies ? scorer.Compute(gray, pixels, *homographies) : scorer.Compute(gray, pixels);
  for (size_t i = 0; i < keypoints->size(); ++i) (*keypoints)[i].stability = result.lambda[i];
  return result.repeatability;
}

}  // namespace ness
