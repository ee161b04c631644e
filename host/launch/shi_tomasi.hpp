// SPDX-License-Identifier: MIT
// Launcher of the Shi-Tomasi family kernels (kernels/detector/: grey.cl, score.cl, nms.cl):
// device grey conversion, dense base score map S (docs/algorithm.md section 2), 5x5 NMS with
// threshold and border, and the sub-pixel Newton step (docs/algorithm.md section 4), plus exact
// top-k selection on the host. INTERNAL (ness::host): libness's Detector uses it, and so can SS-ST
// / NeSS-ST code that needs the NMS candidates and the grey image. Not thread-safe: one pipeline
// per thread.
//
// Device layouts (row-major float, padded so that the kernels never bounds-check):
//   grey:  PaddedLayout{pad = 2}, grey(x, y) at [(y + 2) * pitch + x + 2], 0 outside the image.
//   score: PaddedLayout{pad = nms_size / 2}, -INFINITY outside the image.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "host/buffer.hpp"
#include "host/launch/launch_util.hpp"
#include "host/runtime.hpp"

namespace ness::host {

// A padded W x H float map: element (x, y) at Index(x, y), for x in [-pad, pitch - pad),
// y in [-pad, height + pad).
struct PaddedLayout {
  int width = 0;
  int height = 0;
  int pad = 0;
  int pitch = 0;  // elements per padded row, a multiple of 16
  size_t Index(int x, int y) const {
    return static_cast<size_t>(y + pad) * pitch + static_cast<size_t>(x + pad);
  }
  size_t size() const { return static_cast<size_t>(height + 2 * pad) * pitch; }
};

// One NMS survivor. (x, y): integer pixel (its centre is (x + 0.5, y + 0.5)); score: S there;
// (dx, dy): the raw, unbounded Newton offset of docs/algorithm.md section 4 (0, 0 when det H <= min
// det).
struct Candidate {
  int x = 0;
  int y = 0;
  float score = 0;
  float dx = 0;
  float dy = 0;
};

// The kernels' output record (uint4): S bits, y * width + x, dx bits, dy bits.
struct CandidateRecord {
  uint32_t score_bits;
  uint32_t index;
  uint32_t dx_bits;
  uint32_t dy_bits;
};

// Orders records by score descending, then raster index ascending (a strict total order, so the
// result never depends on the order the device produced them in). Keeps the first k (all when
// k < 0 or k >= size). Never pads. Selection on the host (nth_element + sort); the device
// alternative is TopKRecordsOnDevice (DetectorOptions::select_on_device), slower on PoCL
// (benchmarks/README.md).
void SelectTopK(std::vector<CandidateRecord>* records, int k);

// The dense base score maps score.cl computes (its -DKIND values, in this order); the public
// DetectorKind names the same four plus the detectors built on them.
enum class BaseScore { kShiTomasi = 0, kHarris = 1, kDoH = 2, kLoG = 3 };

struct ShiTomasiConfig {
  BaseScore kind = BaseScore::kShiTomasi;
  int nms_size = 5;  // odd, 1..31
  float harris_k = 0.04f;
  // The Newton step is taken only at a maximum of the quadratic model with
  // det H > subpixel_min_det and det H > subpixel_min_rel_det * S^2 (DetectorOptions).
  float subpixel_min_det = 0.0f;
  float subpixel_min_rel_det = 1e-3f;
  // Rows per work-item of score.cl / nms.cl (tuning). 0: the device's default, 1024 on a CPU
  // (a work-item walks a 16-column strip down the image, which the hardware prefetchers follow:
  // the score kernel took 2.1x as long at 1080p with 32), 32 elsewhere.
  int score_rows = 0;
  // > 0: an extra limit (bytes) on the largest buffer and on their total (see CheckMemory).
  long long memory_limit_bytes = 0;
  // Test hook: extra elements after the end of the grey, score and candidate buffers, filled
  // with kGuardBits when allocated; kernels must never write them.
  int guard = 0;
};

// NaN payload used for guard bands.
constexpr uint32_t kGuardBits = 0x7fc00badu;

class ShiTomasiPipeline {
 public:
  // Throws InvalidArgument on a bad config. Commands go to `queue` (default: runtime's queue);
  // a second pipeline on its own queue of the same context can overlap with this one.
  ShiTomasiPipeline(std::shared_ptr<Runtime> runtime,
                    const ShiTomasiConfig& config,
                    cl::CommandQueue queue = cl::CommandQueue());
  // Waits for pending non-blocking transfers (they reference host memory of this object).
  ~ShiTomasiPipeline();
  ShiTomasiPipeline(const ShiTomasiPipeline&) = delete;
  ShiTomasiPipeline& operator=(const ShiTomasiPipeline&) = delete;

  // Uploads `image` (CV_8U / CV_16U / CV_32F, 1, 3 (BGR) or 4 (BGRA) channels, >= 1 x 1) and
  // enqueues grey conversion and the score map. Asynchronous (the upload too: the Mat is kept
  // referenced, or copied when it does not own its pixels, until it completes; do not write to
  // its pixels before the next blocking call); throws InvalidArgument on a bad image. Buffers
  // are reused while the image size stays the same.
  void ComputeMaps(const cv::Mat& image, KernelTimer* timer = nullptr);

  // Runs NMS (threshold: S > threshold; border: pixels closer than `border` to an edge are
  // never candidates) on the current score map and returns the records, unsorted.
  std::vector<CandidateRecord> NmsRecords(int border,
                                          float threshold,
                                          KernelTimer* timer = nullptr);
  // NmsRecords followed by the top-k selection on the device (kernels/detector/select.cl, a
  // bitonic network on the compacted records): the best min(k, #candidates) records, sorted as
  // SelectTopK sorts them (identical results). Only those are read back.
  std::vector<CandidateRecord> TopKRecordsOnDevice(int k,
                                                   int border,
                                                   float threshold,
                                                   KernelTimer* timer = nullptr);
  // All NMS candidates, sorted by score descending, ties by raster order (y, then x).
  std::vector<Candidate> Candidates(int border, float threshold, KernelTimer* timer = nullptr);
  // The best k of them (exactly min(k, #candidates)), same order.
  std::vector<Candidate> TopK(int k, int border, float threshold, KernelTimer* timer = nullptr);

  // Throws InvalidArgument naming the image size, the bytes needed and the limit when the
  // buffers for a width x height image with `image_bytes` of pixels do not fit the device
  // (CL_DEVICE_MAX_MEM_ALLOC_SIZE per buffer, CL_DEVICE_GLOBAL_MEM_SIZE in total) or
  // config.memory_limit_bytes. ComputeMaps calls it before allocating anything.
  void CheckMemory(int width, int height, size_t image_bytes) const;

  // Valid after ComputeMaps.
  int width() const { return grey_layout_.width; }
  int height() const { return grey_layout_.height; }
  const PaddedLayout& grey_layout() const { return grey_layout_; }
  const PaddedLayout& score_layout() const { return score_layout_; }
  const DeviceBuffer<float>& grey() const { return grey_; }
  const DeviceBuffer<float>& score() const { return score_; }
  // Blocking copies of the image part (CV_32FC1, height x width).
  cv::Mat GreyToHost();
  cv::Mat ScoreToHost();
  // Test hook: replaces the score map by `score` (CV_32FC1, any size >= 1 x 1; the halo stays
  // -INFINITY), so that NMS and the sub-pixel step can be run on an analytic surface.
  void UploadScoreForTest(const cv::Mat& score);
  // Test hook: sets every element of the score buffer (halo and guard included) to `bits`.
  // The NMS relies on a -INFINITY halo, so only ComputeMaps + ScoreToHost are meaningful after.
  void FillScoreBits(uint32_t bits);
  // Whole buffers, padding and guard included (for guard-band tests).
  std::vector<CandidateRecord> CandidateBufferToHost() { return candidates_.ToHost(queue_); }
  std::vector<float> PaddedGreyToHost() { return grey_.ToHost(queue_); }
  std::vector<float> PaddedScoreToHost() { return score_.ToHost(queue_); }

  // The two halves of NmsRecords: EnqueueNms enqueues the NMS and a non-blocking read of the
  // count and returns at once; FinishNms waits for it and reads the records.
  void EnqueueNms(int border, float threshold, KernelTimer* timer = nullptr);
  std::vector<CandidateRecord> FinishNms();

  Runtime& runtime() { return *runtime_; }
  cl::CommandQueue& queue() { return queue_; }
  const ShiTomasiConfig& config() const { return config_; }

 private:
  void Reallocate(int width, int height);
  cl::Kernel& GreyKernel(int depth, int channels);
  Candidate ToCandidate(const CandidateRecord& r) const;
  std::shared_ptr<Runtime> runtime_;
  ShiTomasiConfig config_;
  cl::CommandQueue queue_;
  cv::Mat staged_;          // the pixels of a pending non-blocking upload
  cl::Event upload_event_;  // that upload
  cl::Event count_event_;   // the non-blocking count read of EnqueueNms
  uint32_t pending_count_ = 0;
  PaddedLayout grey_layout_;
  PaddedLayout score_layout_;
  DeviceBuffer<uint8_t> raw_;
  DeviceBuffer<float> grey_;
  DeviceBuffer<float> score_;
  DeviceBuffer<CandidateRecord> candidates_;
  size_t capacity_ = 0;
  DeviceBuffer<uint32_t> count_;
  std::map<int, cl::Kernel> grey_kernels_;
  cl::Kernel score_kernel_;
  cl::Kernel nms_kernel_;
  cl::Kernel bitonic_kernel_;
  DeviceBuffer<CandidateRecord> sorted_;  // power-of-two sort buffer (device selection)
  uint32_t RunNms(int border, float threshold, KernelTimer* timer);
  uint32_t RunNmsWait();
  uint32_t last_count_ = 0;

 public:
  // NMS survivors of the last NmsRecords / TopKRecordsOnDevice.
  uint32_t last_count() const { return last_count_; }
};

// For SS-ST: the grey image (CV_32FC1 in [0, 1]) and every NMS candidate of `image` on the
// Shi-Tomasi score (nms_size window, S > threshold, border), sorted as Candidates() sorts.
struct NmsCandidates {
  cv::Mat grey;
  std::vector<Candidate> candidates;
};
NmsCandidates ComputeShiTomasiCandidates(ShiTomasiPipeline& pipeline,
                                         const cv::Mat& image,
                                         int border,
                                         float threshold);

// Checks the image contract of ComputeMaps; returns "" or the reason it is rejected.
std::string CheckDetectorImage(const cv::Mat& image);

}  // namespace ness::host
