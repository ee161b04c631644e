// SPDX-License-Identifier: MIT
// The base detectors (Shi-Tomasi, Harris, DoH, LoG) on one device: grey, score map, NMS and
// sub-pixel offsets on the device (host/launch/shi_tomasi), exact top-k on the host.
#include "libness/src/base_detector.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>
#include <vector>

#include "base/util/parallel_for.hpp"
#include "host/launch/shi_tomasi.hpp"
#include "host/runtime.hpp"
#include "libness/src/subpixel_tensor.hpp"

namespace ness::internal {
namespace {

class BaseDetector : public Detector {
 public:
  explicit BaseDetector(const DetectorOptions& options)
      : options_(options), runtime_(host::Runtime::Create(options.device)) {
    config_ = PipelineConfig(options, BaseScoreOf(options.kind));
    config_.harris_k = options.harris_k;
    config_.memory_limit_bytes = options.device_memory_limit_bytes;
    pipeline_ = std::make_unique<host::ShiTomasiPipeline>(runtime_, config_);
  }

  Detection Detect(const cv::Mat& image, const DetectOptions& detect_options) override {
    const auto start = std::chrono::steady_clock::now();
    host::KernelTimer timer;
    Start(*pipeline_, image, &timer);
    return Finish(*pipeline_, image, detect_options, &timer, start);
  }

  // Two pipelines on two queues: while the host selects, refines and converts image i, the
  // device uploads and processes image i + 1 (non-blocking uploads, the NMS count read by event).
  std::vector<Detection> DetectBatch(const std::vector<cv::Mat>& images,
                                     const DetectOptions& detect_options) override {
    if (images.size() < 2 || options_.select_on_device)
      return Detector::DetectBatch(images, detect_options);
    if (!second_) {
      cl_int status = CL_SUCCESS;
      cl::CommandQueue queue(
          runtime_->context(), runtime_->device(), CL_QUEUE_PROFILING_ENABLE, &status);
      NESS_CL_CHECK(status, "clCreateCommandQueue", "DetectBatch second queue");
      second_ = std::make_unique<host::ShiTomasiPipeline>(runtime_, config_, queue);
    }
    host::ShiTomasiPipeline* p[2] = {pipeline_.get(), second_.get()};
    host::KernelTimer timers[2];
    std::chrono::steady_clock::time_point starts[2];
    std::vector<Detection> out;
    out.reserve(images.size());
    starts[0] = std::chrono::steady_clock::now();
    Start(*p[0], images[0], &timers[0]);
    for (size_t i = 0; i < images.size(); ++i) {
      const int cur = static_cast<int>(i % 2), next = 1 - cur;
      if (i + 1 < images.size()) {
        starts[next] = std::chrono::steady_clock::now();
        timers[next] = host::KernelTimer();
        Start(*p[next], images[i + 1], &timers[next]);
      }
      out.push_back(Finish(*p[cur], images[i], detect_options, &timers[cur], starts[cur]));
    }
    return out;
  }

  const DetectorOptions& options() const override { return options_; }
  const DeviceInfo& device() const override { return runtime_->info(); }
  DetectTimings last_timings() const override { return timings_; }

 private:
  // Enqueues upload, grey, score and (host selection) the NMS; returns without waiting.
  void Start(host::ShiTomasiPipeline& pipeline, const cv::Mat& image, host::KernelTimer* timer) {
    pipeline.ComputeMaps(image, timer);
    if (!options_.select_on_device)
      pipeline.EnqueueNms(options_.border, options_.score_threshold, timer);
  }

  Detection Finish(host::ShiTomasiPipeline& pipeline,
                   const cv::Mat& image,
                   const DetectOptions& detect_options,
                   host::KernelTimer* timer,
                   std::chrono::steady_clock::time_point start) {
    timings_ = {};
    timings_.upload_ms = MsSince(start);
    std::vector<host::CandidateRecord> records;
    auto select_start = std::chrono::steady_clock::now();
    if (options_.select_on_device) {
      records = pipeline.TopKRecordsOnDevice(
          options_.num_keypoints, options_.border, options_.score_threshold, timer);
      timings_.num_candidates = static_cast<int>(pipeline.last_count());
    } else {
      records = pipeline.FinishNms();
      select_start = std::chrono::steady_clock::now();
      timings_.num_candidates = static_cast<int>(records.size());
      host::SelectTopK(&records, options_.num_keypoints);
    }
    const bool tensor =
        options_.subpixel && options_.subpixel_method == SubpixelMethod::kTensor &&
        (options_.kind == DetectorKind::kShiTomasi || options_.kind == DetectorKind::kHarris);
    cv::Mat grey;
    const auto subpixel_start = std::chrono::steady_clock::now();
    if (tensor) grey = pipeline.GreyToHost();
    const float harris_k = options_.kind == DetectorKind::kHarris ? options_.harris_k : -1.0f;
    // kTensor offsets, independent per keypoint: computed on up to 4 threads (same results).
    std::vector<cv::Point2f> tensor_offsets;
    if (tensor) {
      tensor_offsets.resize(records.size());
      auto work = [&](size_t begin, size_t end) {
        for (size_t i = begin; i < end; ++i) {
          const auto& r = records[i];
          tensor_offsets[i] =
              TensorSubpixelOffset(grey,
                                   static_cast<int>(r.index % static_cast<uint32_t>(image.cols)),
                                   static_cast<int>(r.index / static_cast<uint32_t>(image.cols)),
                                   harris_k);
        }
      };
      const size_t threads =
          records.size() < 256 ? 1 : std::clamp<size_t>(std::thread::hardware_concurrency(), 1, 4);
      const size_t chunk = (records.size() + threads - 1) / threads;
      util::ParallelFor(threads, static_cast<int>(threads), [&](size_t t) {
        work(std::min(records.size(), t * chunk), std::min(records.size(), (t + 1) * chunk));
      });
    }
    Detection out;
    out.width = image.cols;
    out.height = image.rows;
    out.keypoints.reserve(records.size());
    for (size_t i = 0; i < records.size(); ++i) {
      const auto& r = records[i];
      Keypoint k;
      float s, dx, dy;
      std::memcpy(&s, &r.score_bits, sizeof(float));
      std::memcpy(&dx, &r.dx_bits, sizeof(float));
      std::memcpy(&dy, &r.dy_bits, sizeof(float));
      const int px = static_cast<int>(r.index % static_cast<uint32_t>(image.cols));
      const int py = static_cast<int>(r.index / static_cast<uint32_t>(image.cols));
      if (!options_.subpixel) dx = dy = 0.0f;
      if (tensor) {
        dx = tensor_offsets[i].x;
        dy = tensor_offsets[i].y;
      } else {
        ApplySubpixelPolicy(options_.subpixel_outlier, &dx, &dy);
      }
      k.x = static_cast<float>(px) + 0.5f + dx;
      k.y = static_cast<float>(py) + 0.5f + dy;
      k.score = s;
      k.base_score = s;
      out.keypoints.push_back(k);
    }
    timings_.select_ms = MsSince(select_start);
    if (tensor) timings_.subpixel_ms = MsSince(subpixel_start);
    if (detect_options.keep_maps) out.score_map = pipeline.ScoreToHost();
    const auto ms = timer->Collect();
    SetKernelTimings(ms, &timings_);
    timings_.total_ms = MsSince(start);
    return out;
  }

  DetectorOptions options_;
  host::ShiTomasiConfig config_;
  std::shared_ptr<host::Runtime> runtime_;
  std::unique_ptr<host::ShiTomasiPipeline> pipeline_;
  std::unique_ptr<host::ShiTomasiPipeline> second_;  // DetectBatch's second queue
  DetectTimings timings_;
};

}  // namespace

host::ShiTomasiConfig PipelineConfig(const DetectorOptions& options, host::BaseScore kind) {
  host::ShiTomasiConfig config;
  config.kind = kind;
  config.nms_size = options.nms_size;
  config.subpixel_min_det = options.subpixel_min_det;
  config.subpixel_min_rel_det = options.subpixel_min_rel_det;
  return config;
}

double MsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

void SetKernelTimings(const std::map<std::string, double>& kernel_ms, DetectTimings* timings) {
  auto get = [&kernel_ms](const char* name) {
    auto it = kernel_ms.find(name);
    return it == kernel_ms.end() ? 0.0 : it->second;
  };
  timings->grey_ms = get("detector_grey");
  timings->score_ms = get("detector_score");
  timings->nms_ms = get("detector_nms");
  timings->sort_ms = get("detector_bitonic_step");
}

host::BaseScore BaseScoreOf(DetectorKind kind) {
  switch (kind) {
    case DetectorKind::kShiTomasi:
      return host::BaseScore::kShiTomasi;
    case DetectorKind::kHarris:
      return host::BaseScore::kHarris;
    case DetectorKind::kDoH:
      return host::BaseScore::kDoH;
    case DetectorKind::kLoG:
      return host::BaseScore::kLoG;
    default:
      throw InvalidArgument("ShiTomasiPipeline: detector '" + ToString(kind) +
                            "' has no base score map (use shi-tomasi, harris, doh or log)");
  }
}

void ApplySubpixelPolicy(SubpixelOutlier policy, float* dx, float* dy) {
  const bool outlier = !(std::abs(*dx) <= 0.5f && std::abs(*dy) <= 0.5f);
  if (!outlier) return;
  switch (policy) {
    case SubpixelOutlier::kKeep:
      if (std::isfinite(*dx) && std::isfinite(*dy)) return;
      *dx = *dy = 0.0f;  // never report a non-finite coordinate
      return;
    case SubpixelOutlier::kClamp:
      *dx = std::isfinite(*dx) ? std::clamp(*dx, -0.5f, 0.5f) : 0.0f;
      *dy = std::isfinite(*dy) ? std::clamp(*dy, -0.5f, 0.5f) : 0.0f;
      return;
    case SubpixelOutlier::kDiscard:
      *dx = *dy = 0.0f;
      return;
  }
}

std::unique_ptr<Detector> CreateBaseDetector(const DetectorOptions& options) {
  return std::make_unique<BaseDetector>(options);
}

}  // namespace ness::internal
