// SPDX-License-Identifier: MIT
// FeatureExtractor (ness/eval/eval_features.hpp): our detectors through ness::Detector, OpenCV's
// (sift, orb, akaze, cv-shi-tomasi) by name with their thresholds at the floor and the k
// strongest distinct locations kept, then one shared descriptor step at a fixed upright support
// size.
#include "ness/eval/eval_features.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <utility>

#include "ness/descriptor.hpp"
#include "ness/detector.hpp"
#include "ness/error.hpp"

#include "base/util/check_options.hpp"

namespace ness {
namespace {

const std::vector<std::string> kOurs = {
    "shi-tomasi", "harris", "doh", "log", "ss-st", "rs-st", "ness-st"};
const std::vector<std::string> kOpenCv = {"sift", "orb", "akaze", "cv-shi-tomasi"};
const std::vector<std::string> kDescriptors = {"rootsift", "sift", "orb", "brisk"};

bool Contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

std::string Join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

cv::Mat ToGray8(const cv::Mat& image) {
  if (image.empty()) throw InvalidArgument("FeatureExtractor: empty image");
  if (image.depth() != CV_8U) throw InvalidArgument("FeatureExtractor: image must be 8-bit");
  cv::Mat gray;
  if (image.channels() == 1) {
    gray = image;
  } else if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  } else {
    throw InvalidArgument("FeatureExtractor: image must have 1, 3 or 4 channels");
  }
  return gray;
}

// The OpenCV detectors' settings. Each detector's own ranking (SIFT and AKAZE: the response of
// the extremum; ORB: the Harris score; Shi-Tomasi: the smallest eigenvalue) picks the k
// keypoints, so its threshold only decides how many candidates there are: at OpenCV's
// defaults (SIFT contrast 0.04, AKAZE 0.001, FAST 20, quality 0.01 of the best corner) a dim or
// flat photo keeps a few hundred or none, and the comparison at k would be unfair. At the floor
// the k strongest are the same as at the defaults whenever the defaults leave k or more.
constexpr int kSiftOctaveLayers = 3;
constexpr double kSiftContrastThreshold = 0.0;  // OpenCV default 0.04
constexpr double kSiftEdgeThreshold = 10.0;     // OpenCV default (a shape test, kept)
constexpr double kSiftSigma = 1.6;
constexpr float kAkazeThreshold = 0.0f;  // OpenCV default 0.001
constexpr int kAkazeOctaves = 4;
constexpr int kAkazeOctaveLayers = 4;
constexpr float kOrbScaleFactor = 1.2f;
constexpr int kOrbLevels = 8;
constexpr int kOrbEdgeThreshold = 31;
constexpr int kOrbPatchSize = 31;
constexpr int kOrbFastThreshold = 0;  // OpenCV default 20
// cv::goodFeaturesToTrack needs a quality level > 0 (relative to the best corner's eigenvalue):
// 1e-9 keeps, in practice, every local maximum with a positive eigenvalue.
constexpr double kGfttQualityLevel = 1e-9;  // the previous setting here: 1e-4
constexpr double kGfttMinDistance = 2.0;
constexpr int kGfttBlockSize = 3;

// Strongest first; equal scores in raster order, so the order never depends on the detector's
// internal enumeration.
void SortAndTruncate(std::vector<cv::KeyPoint>* kps, int k) {
  std::stable_sort(kps->begin(), kps->end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
    if (a.response != b.response) return a.response > b.response;
    if (a.pt.y != b.pt.y) return a.pt.y < b.pt.y;
    return a.pt.x < b.pt.x;
  });
  if (static_cast<int>(kps->size()) > k) kps->resize(k);
}

// The shortest decimal that reads back as `v`, as a double (0.003f gives 0.003, not
// 0.0030000000260770321), so that result files show the value that was set.
double ShortestDecimal(float v) {
  for (int digits = 1; digits < 9; ++digits) {
    const double d =
        std::strtod(cv::format("%.*g", digits, static_cast<double>(v)).c_str(), nullptr);
    if (static_cast<float>(d) == v) return d;
  }
  return v;
}

// One keypoint per location, the strongest, in SortAndTruncate's order. SIFT reports a keypoint
// once per dominant orientation and ORB can find a location on two pyramid levels; with the
// shared upright descriptor such copies would be identical features.
void KeepOnePerLocation(std::vector<cv::KeyPoint>* kps) {
  SortAndTruncate(kps, static_cast<int>(kps->size()));
  std::set<std::pair<float, float>> seen;
  std::vector<cv::KeyPoint> kept;
  kept.reserve(kps->size());
  for (const auto& k : *kps)
    if (seen.emplace(k.pt.x, k.pt.y).second) kept.push_back(k);
  *kps = std::move(kept);
}

// ORB spreads its budget over the pyramid levels and may report one location twice: it is
// asked for k + k/8 + 16, doubled (up to three times) while that leaves fewer than k distinct
// locations and ORB still finds more.
std::vector<cv::KeyPoint> DetectOrb(const cv::Mat& gray, int k) {
  int budget = k + k / 8 + 16;
  std::vector<cv::KeyPoint> kps;
  size_t previous = 0;
  for (int attempt = 0; attempt < 4; ++attempt) {
    kps.clear();
    cv::ORB::create(budget,
                    kOrbScaleFactor,
                    kOrbLevels,
                    kOrbEdgeThreshold,
                    0,
                    2,
                    cv::ORB::HARRIS_SCORE,
                    kOrbPatchSize,
                    kOrbFastThreshold)
        ->detect(gray, kps);
    const size_t found = kps.size();
    KeepOnePerLocation(&kps);
    if (static_cast<int>(kps.size()) >= k || found <= previous) break;
    previous = found;
    budget *= 2;
  }
  return kps;
}

class ExtractorImpl : public FeatureExtractor {
 public:
  explicit ExtractorImpl(const FeatureOptions& options) : options_(options) {
    if (Contains(kOurs, options.detector)) {
      DetectorOptions d;
      d.kind = ParseDetectorKind(options.detector);
      d.num_keypoints = options.num_keypoints;
      d.score_threshold = options.score_threshold;
      d.stability_saliency_threshold = options.stability_saliency_threshold;
      d.ness_saliency_threshold = options.ness_saliency_threshold;
      // The paper's protocol: the authors' sub-pixel step (docs/algorithm.md section 4, the
      // library's default), not kTensor. Measured on graf1 -> graf3 (2048 Shi-Tomasi, RootSIFT at
      // 12 px, mutual NN, matches within 3 px of the true homography): median residual kNewton
      // 0.715 px, kTensor 0.678 px, integer 0.830 px; the RANSAC corner error of
      // tests/eval/graf_test is 1.93 px with kNewton and 3.67 px with kTensor (one RANSAC outcome
      // on ~115 inliers).
      d.subpixel_method =
          options.subpixel == "tensor" ? SubpixelMethod::kTensor : SubpixelMethod::kNewton;
      d.subpixel = options.subpixel != "none";
      if (options.subpixel == "newton-authors") {
        d.subpixel_min_det = 1e-3f;
        d.subpixel_min_rel_det = 0.0f;
      }
      d.device = options.device;
      d.model_path = options.model;  // ness-st only; "" fails DetectorOptions::Check
      detector_ = Detector::Create(d);
    }
  }

  Features Extract(const cv::Mat& image) override {
    cv::Mat gray = ToGray8(image);
    Features f;
    f.width = image.cols;
    f.height = image.rows;
    std::vector<cv::KeyPoint> kps;
    if (detector_) {
      // Already the best k in the detector's own ranking (SS-ST / RS-ST: salient group first).
      Detection det = detector_->Detect(image);
      for (const auto& k : det.keypoints) {
        kps.emplace_back(ToOpenCvPoint(k), options_.patch_size, -1.f, k.score);
      }
    } else {
      kps = DetectOpenCv(gray);
      SortAndTruncate(&kps, options_.num_keypoints);
    }
    for (const auto& k : kps) {
      f.points.push_back(k.pt);
      f.scores.push_back(k.response);
    }
    f.descriptors =
        DescribePoints(gray, options_.descriptor, options_.patch_size, &f.points, &f.scores);
    return f;
  }

  const FeatureOptions& options() const override { return options_; }

 private:
  // Every candidate at the floor thresholds, one per location (Extract keeps the best k).
  std::vector<cv::KeyPoint> DetectOpenCv(const cv::Mat& gray) const {
    std::vector<cv::KeyPoint> kps;
    const std::string& name = options_.detector;
    if (name == "sift") {
      // nfeatures 0: all of them, so that orientation copies do not use up the budget.
      cv::SIFT::create(0, kSiftOctaveLayers, kSiftContrastThreshold, kSiftEdgeThreshold, kSiftSigma)
          ->detect(gray, kps);
    } else if (name == "orb") {
      return DetectOrb(gray, options_.num_keypoints);
    } else if (name == "akaze") {
      cv::AKAZE::create(cv::AKAZE::DESCRIPTOR_MLDB,
                        0,
                        3,
                        kAkazeThreshold,
                        kAkazeOctaves,
                        kAkazeOctaveLayers,
                        cv::KAZE::DIFF_PM_G2)
          ->detect(gray, kps);
    } else if (name == "cv-shi-tomasi") {
      std::vector<cv::Point2f> corners;
      cv::goodFeaturesToTrack(gray,
                              corners,
                              options_.num_keypoints,
                              kGfttQualityLevel,
                              kGfttMinDistance,
                              cv::noArray(),
                              kGfttBlockSize);
      cv::Mat eig;
      cv::cornerMinEigenVal(gray, eig, kGfttBlockSize);
      for (const auto& c : corners) {
        kps.emplace_back(c, 1.f, -1.f, eig.at<float>(cvRound(c.y), cvRound(c.x)));
      }
    }
    KeepOnePerLocation(&kps);
    return kps;
  }

  FeatureOptions options_;
  std::unique_ptr<Detector> detector_;
};

}  // namespace

bool FeatureOptions::Check(std::string* error) const {
  std::ostringstream msg;
  if (!Contains(kOurs, detector) && !Contains(kOpenCv, detector)) {
    msg << "Invalid FeatureOptions::detector = '" << detector << "'. Valid: " << Join(kOurs) << ", "
        << Join(kOpenCv);
  } else if (!Contains(kDescriptors, descriptor)) {
    msg << "Invalid FeatureOptions::descriptor = '" << descriptor
        << "'. Valid: " << Join(kDescriptors);
  } else if (num_keypoints < 1) {
    msg << "Invalid FeatureOptions::num_keypoints = " << num_keypoints
        << ". Violated constraint: num_keypoints >= 1";
  } else if (!(patch_size > 0 && patch_size <= kMaxDescriptorKeypointSize)) {
    msg << "Invalid FeatureOptions::patch_size = " << patch_size
        << " (--patch-size). Violated constraint: patch_size in (0, 1024] pixels";
  } else if (subpixel != "newton" && subpixel != "newton-authors" && subpixel != "tensor" &&
             subpixel != "none") {
    msg << "Invalid FeatureOptions::subpixel = '" << subpixel
        << "'. Valid: newton, newton-authors, tensor, none";
  } else if (!(score_threshold >= 0) || !std::isfinite(score_threshold)) {
    msg << "Invalid FeatureOptions::score_threshold = " << score_threshold
        << ". Violated constraint: finite and >= 0";
  } else if (!(ness_saliency_threshold >= 0) || !std::isfinite(ness_saliency_threshold)) {
    msg << "Invalid FeatureOptions::ness_saliency_threshold = " << ness_saliency_threshold
        << ". Violated constraint: finite and >= 0";
  } else if (!(stability_saliency_threshold >= 0) || !std::isfinite(stability_saliency_threshold)) {
    msg << "Invalid FeatureOptions::stability_saliency_threshold = " << stability_saliency_threshold
        << ". Violated constraint: finite and >= 0";
  } else {
    std::string device_error;
    if (!device.Check(&device_error)) msg << device_error;
  }
  if (msg.str().empty()) return true;
  if (error) *error = msg.str();
  return false;
}

DetectorSettings FeatureOptions::EffectiveSettings() const {
  DetectorSettings s;
  const char* strongest = "the k strongest, one per location";
  if (detector == "sift") {
    s.numeric = {{"sift_octave_layers", kSiftOctaveLayers},
                 {"sift_contrast_threshold", kSiftContrastThreshold},
                 {"sift_edge_threshold", kSiftEdgeThreshold},
                 {"sift_sigma", kSiftSigma}};
    s.text["selection"] = std::string(strongest) + " (response)";
  } else if (detector == "akaze") {
    s.numeric = {{"akaze_threshold", kAkazeThreshold},
                 {"akaze_octaves", kAkazeOctaves},
                 {"akaze_octave_layers", kAkazeOctaveLayers}};
    s.text["akaze_diffusivity"] = "pm_g2";
    s.text["selection"] = std::string(strongest) + " (response)";
  } else if (detector == "orb") {
    s.numeric = {{"orb_scale_factor", kOrbScaleFactor},
                 {"orb_levels", kOrbLevels},
                 {"orb_edge_threshold", kOrbEdgeThreshold},
                 {"orb_patch_size", kOrbPatchSize},
                 {"orb_fast_threshold", kOrbFastThreshold}};
    s.text["selection"] = std::string(strongest) +
                          " (Harris score) of ORB asked for k + k/8 + 16 (doubled while fewer "
                          "than k distinct locations)";
  } else if (detector == "cv-shi-tomasi") {
    s.numeric = {{"gftt_quality_level", kGfttQualityLevel},
                 {"gftt_min_distance", kGfttMinDistance},
                 {"gftt_block_size", kGfttBlockSize}};
    s.text["selection"] = "cv::goodFeaturesToTrack, k corners (smallest eigenvalue)";
  } else if (Contains(kOurs, detector)) {
    const DetectorOptions d;
    s.numeric = {{"nms_size", d.nms_size},
                 {"border", d.border},
                 {"subpixel_min_det", subpixel == "newton-authors" ? 1e-3 : d.subpixel_min_det},
                 {"subpixel_min_rel_det",
                  subpixel == "newton-authors" ? 0.0 : ShortestDecimal(d.subpixel_min_rel_det)}};
    s.text["subpixel"] = subpixel;
    if (detector == "ness-st") {
      s.text["model"] = model;
      s.numeric["ness_saliency_threshold"] = ShortestDecimal(ness_saliency_threshold);
    }
    s.text["selection"] = "the k best NMS candidates with base score > score_threshold";
    if (detector == "ss-st" || detector == "rs-st") {
      const StabilityOptions& st = d.stability;
      s.numeric["stability_saliency_threshold"] = ShortestDecimal(stability_saliency_threshold);
      s.numeric["stability_num_homographies"] = st.num_homographies;
      s.numeric["stability_scale_factor"] = st.scale_factor;
      s.numeric["stability_seed"] = static_cast<double>(st.seed);
      s.text["selection"] =
          std::string(
              "k NMS candidates with base score > score_threshold: those above "
              "stability_saliency_threshold first, then (when fewer than k) the others, "
              "each group by ") +
          (detector == "ss-st" ? "smallest lambda" : "largest RS, then smallest lambda");
    }
  }
  return s;
}

std::vector<std::string> EvalDetectorNames() {
  std::vector<std::string> out = kOurs;
  out.insert(out.end(), kOpenCv.begin(), kOpenCv.end());
  return out;
}

std::vector<std::string> EvalDescriptorNames() { return kDescriptors; }

bool EvalDetectorAvailable(const std::string& name) {
  return Contains(kOpenCv, name) || Contains(kOurs, name);
}

std::unique_ptr<FeatureExtractor> FeatureExtractor::Create(const FeatureOptions& options) {
  util::ThrowIfInvalid(options);
  return std::make_unique<ExtractorImpl>(options);
}

cv::Mat DescribePoints(const cv::Mat& gray_in,
                       const std::string& descriptor,
                       float patch_size,
                       std::vector<cv::Point2f>* points,
                       std::vector<float>* scores) {
  if (!Contains(kDescriptors, descriptor))
    throw InvalidArgument("DescribePoints: unknown descriptor '" + descriptor +
                          "'. Valid: " + Join(kDescriptors));
  // The shared implementation (ness/descriptor.hpp).
  PointDescriptors d = DescribeAtPoints(ToGray8(gray_in), *points, descriptor, patch_size);
  if (d.kept.size() != points->size()) {
    std::vector<cv::Point2f> kept_points;
    std::vector<float> kept_scores;
    for (const int i : d.kept) {
      kept_points.push_back((*points)[i]);
      if (scores) kept_scores.push_back((*scores)[i]);
    }
    *points = std::move(kept_points);
    if (scores) *scores = std::move(kept_scores);
  }
  return d.descriptors;
}

}  // namespace ness
