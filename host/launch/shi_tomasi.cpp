// SPDX-License-Identifier: MIT
// Shi-Tomasi family launcher: buffer management, kernel variants, host top-k (see the header).
#include "host/launch/shi_tomasi.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>

#include "ness/error.hpp"

namespace ness::host {
namespace {

constexpr int kCols = 16;     // lanes per work-item (float16)
constexpr int kGreyPad = 2;   // DETECTOR_GREY_PAD
constexpr int kGreyRows = 8;  // GREY_ROWS

float BitsToFloat(uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, sizeof(f));
  return f;
}

int KindIndex(BaseScore kind) {
  const int index = static_cast<int>(kind);
  if (index < 0 || index > 3) throw InvalidArgument("ShiTomasiPipeline: unknown base score");
  return index;
}

// Candidates are at least nms radius + 1 apart (Chebyshev), so each (r+1) x (r+1) block holds
// at most one: a capacity that can never overflow.
size_t CandidateCapacity(int width, int height, int radius) {
  const size_t b = static_cast<size_t>(radius) + 1;
  return ((width + b - 1) / b) * ((height + b - 1) / b);
}

enum class CopyDirection { kToDevice, kToHost };

// Copies the unpadded interior of a padded device map to or from `mat` (CV_32FC1, the layout's
// size), blocking.
void CopyPaddedRect(cl::CommandQueue& queue,
                    const DeviceBuffer<float>& buffer,
                    const PaddedLayout& layout,
                    cv::Mat* mat,
                    CopyDirection direction) {
  const std::array<size_t, 3> org{layout.pad * sizeof(float), size_t(layout.pad), 0}, zero{};
  const std::array<size_t, 3> reg{mat->cols * sizeof(float), size_t(mat->rows), 1};
  const cl::Buffer& b = buffer.buffer();
  const size_t pitch = layout.pitch * sizeof(float), step = mat->step[0];
  const bool write = direction == CopyDirection::kToDevice;
  const cl_int status =
      write ? queue.enqueueWriteBufferRect(b, CL_TRUE, org, zero, reg, pitch, 0, step, 0, mat->data)
            : queue.enqueueReadBufferRect(b, CL_TRUE, org, zero, reg, pitch, 0, step, 0, mat->data);
  NESS_CL_CHECK(
      status, write ? "clEnqueueWriteBufferRect" : "clEnqueueReadBufferRect", "padded map");
}
}  // namespace

void SelectTopK(std::vector<CandidateRecord>* records, int k) {
  auto better = [](const CandidateRecord& a, const CandidateRecord& b) {
    const float sa = BitsToFloat(a.score_bits);
    const float sb = BitsToFloat(b.score_bits);
    if (sa != sb) return sa > sb;
    return a.index < b.index;
  };
  if (k < 0 || static_cast<size_t>(k) >= records->size()) {
    std::sort(records->begin(), records->end(), better);
    return;
  }
  std::nth_element(records->begin(), records->begin() + k, records->end(), better);
  records->resize(k);
  std::sort(records->begin(), records->end(), better);
}

std::string CheckDetectorImage(const cv::Mat& image) {
  if (image.empty() || image.cols < 1 || image.rows < 1) return "the image is empty (0 x 0)";
  if (image.dims != 2) return "the image has " + std::to_string(image.dims) + " dimensions, not 2";
  const int depth = image.depth();
  if (depth != CV_8U && depth != CV_16U && depth != CV_32F)
    return "unsupported pixel depth " + std::to_string(depth) + " (need CV_8U, CV_16U or CV_32F)";
  const int ch = image.channels();
  if (ch != 1 && ch != 3 && ch != 4)
    return "unsupported channel count " + std::to_string(ch) + " (need 1, 3 or 4)";
  if (static_cast<double>(image.cols) * image.rows >= 2147483647.0)
    return "the image has too many pixels (" + std::to_string(image.cols) + " x " +
           std::to_string(image.rows) + "; limit 2^31 - 1)";
  return "";
}

ShiTomasiPipeline::ShiTomasiPipeline(std::shared_ptr<Runtime> runtime,
                                     const ShiTomasiConfig& config,
                                     cl::CommandQueue queue)
    : runtime_(std::move(runtime)), config_(config), queue_(std::move(queue)) {
  if (!queue_()) queue_ = runtime_->queue();
  if (config.nms_size < 1 || config.nms_size > 31 || config.nms_size % 2 == 0)
    throw InvalidArgument("ShiTomasiPipeline: nms_size = " + std::to_string(config.nms_size) +
                          " must be odd and in [1, 31]");
  if (config.score_rows < 0) throw InvalidArgument("ShiTomasiPipeline: score_rows must be >= 0");
  if (config_.score_rows == 0) config_.score_rows = runtime_->is_cpu() ? 1024 : 32;
  const int kind = KindIndex(config.kind);
  const std::string rows = " -DROWS=" + std::to_string(config_.score_rows);
  score_kernel_ = runtime_->GetKernel(
      "detector/score.cl", "detector_score", "-DKIND=" + std::to_string(kind) + rows);
  nms_kernel_ = runtime_->GetKernel("detector/nms.cl",
                                    "detector_nms",
                                    "-DNMS_RADIUS=" + std::to_string(config.nms_size / 2) + rows);
  count_ = DeviceBuffer<uint32_t>(runtime_->context(), 1);
}

ShiTomasiPipeline::~ShiTomasiPipeline() {
  // Errors cannot be reported from a destructor; the waits only keep memory alive.
  if (upload_event_()) upload_event_.wait();
  if (count_event_()) count_event_.wait();
}

cl::Kernel& ShiTomasiPipeline::GreyKernel(int depth, int channels) {
  const int key = depth * 8 + channels;
  auto it = grey_kernels_.find(key);
  if (it != grey_kernels_.end()) return it->second;
  const int depth_code = depth == CV_8U ? 0 : depth == CV_16U ? 1 : 2;
  const std::string options = "-DDEPTH=" + std::to_string(depth_code) +
                              " -DCHANNELS=" + std::to_string(channels) +
                              " -DGREY_ROWS=" + std::to_string(kGreyRows);
  return grey_kernels_[key] = runtime_->GetKernel("detector/grey.cl", "detector_grey", options);
}

namespace {
template <typename T, typename P>
void FillTail(cl::CommandQueue& queue, DeviceBuffer<T>& buffer, size_t from, const P& pattern) {
  if (buffer.size() <= from) return;
  NESS_CL_CHECK(queue.enqueueFillBuffer(
                    buffer.buffer(), pattern, from * sizeof(T), (buffer.size() - from) * sizeof(T)),
                "clEnqueueFillBuffer",
                "guard band");
}
}  // namespace

void ShiTomasiPipeline::FillScoreBits(uint32_t bits) {
  NESS_CL_CHECK(queue_.enqueueFillBuffer(score_.buffer(), bits, 0, score_.bytes()),
                "clEnqueueFillBuffer",
                "score");
}

void ShiTomasiPipeline::UploadScoreForTest(const cv::Mat& score) {
  if (score.type() != CV_32FC1 || score.empty())
    throw InvalidArgument("UploadScoreForTest: need a non-empty CV_32FC1 map");
  Reallocate(score.cols, score.rows);
  cv::Mat m = score.isContinuous() ? score : score.clone();
  CopyPaddedRect(queue_, score_, score_layout_, &m, CopyDirection::kToDevice);
}

void ShiTomasiPipeline::Reallocate(int width, int height) {
  if (width == grey_layout_.width && height == grey_layout_.height) return;
  const int radius = config_.nms_size / 2;
  const int cols = static_cast<int>(RoundUp(width, kCols));
  grey_layout_ = {width, height, kGreyPad, cols + kCols};
  score_layout_ = {width, height, radius, static_cast<int>(RoundUp(cols + 2 * radius, kCols))};
  const size_t guard = static_cast<size_t>(std::max(config_.guard, 0));
  auto& queue = queue_;
  grey_ = DeviceBuffer<float>(runtime_->context(), grey_layout_.size() + guard);
  FillTail(queue, grey_, grey_layout_.size(), kGuardBits);
  score_ = DeviceBuffer<float>(runtime_->context(), score_layout_.size() + guard);
  // The score kernel writes only the image rows; the halo stays -INFINITY (max-pool padding).
  FillTail(queue, score_, 0, -std::numeric_limits<float>::infinity());
  FillTail(queue, score_, score_layout_.size(), kGuardBits);
  capacity_ = CandidateCapacity(width, height, radius);
  candidates_ = DeviceBuffer<CandidateRecord>(runtime_->context(), capacity_ + guard);
  const CandidateRecord guard_record{kGuardBits, kGuardBits, kGuardBits, kGuardBits};
  FillTail(queue, candidates_, capacity_, guard_record);
}

void ShiTomasiPipeline::CheckMemory(int width, int height, size_t image_bytes) const {
  const int radius = config_.nms_size / 2;
  const size_t cols = RoundUp(width, kCols);
  const size_t grey = (static_cast<size_t>(height) + 2 * kGreyPad) * (cols + kCols) * 4;
  const size_t score =
      (static_cast<size_t>(height) + 2 * radius) * RoundUp(cols + 2 * radius, kCols) * 4;
  const size_t cand = CandidateCapacity(width, height, radius) * sizeof(CandidateRecord);
  const size_t largest = std::max({image_bytes, grey, score, cand});
  const size_t total = image_bytes + grey + score + cand;
  const auto& info = runtime_->info();
  long long alloc_limit = info.max_alloc_bytes, total_limit = info.global_memory_bytes;
  std::string alloc_name = "CL_DEVICE_MAX_MEM_ALLOC_SIZE", total_name = "CL_DEVICE_GLOBAL_MEM_SIZE";
  if (config_.memory_limit_bytes > 0 &&
      (alloc_limit <= 0 || config_.memory_limit_bytes < alloc_limit)) {
    alloc_limit = config_.memory_limit_bytes;
    alloc_name = "DetectorOptions::device_memory_limit_bytes";
  }
  if (config_.memory_limit_bytes > 0 &&
      (total_limit <= 0 || config_.memory_limit_bytes < total_limit)) {
    total_limit = config_.memory_limit_bytes;
    total_name = "DetectorOptions::device_memory_limit_bytes";
  }
  const std::string size = std::to_string(width) + " x " + std::to_string(height);
  if (alloc_limit > 0 && largest > static_cast<size_t>(alloc_limit))
    throw InvalidArgument("Detector: the image (" + size + " pixels) is too large for the device " +
                          runtime_->info().name + ": its largest buffer needs " +
                          std::to_string(largest) + " bytes, more than the limit " + alloc_name +
                          " = " + std::to_string(alloc_limit) + " bytes");
  if (total_limit > 0 && total > static_cast<size_t>(total_limit))
    throw InvalidArgument("Detector: the image (" + size + " pixels) is too large for the device " +
                          runtime_->info().name + ": its buffers need " + std::to_string(total) +
                          " bytes in total, more than the limit " + total_name + " = " +
                          std::to_string(total_limit) + " bytes");
}

void ShiTomasiPipeline::ComputeMaps(const cv::Mat& image, KernelTimer* timer) {
  const std::string problem = CheckDetectorImage(image);
  if (!problem.empty()) throw InvalidArgument("Detector: " + problem);
  CheckMemory(image.cols, image.rows, image.total() * image.elemSize());
  Reallocate(image.cols, image.rows);
  if (upload_event_()) {
    NESS_CL_CHECK(upload_event_.wait(), "clWaitForEvents", "upload");  // before staged_ is reused
    upload_event_ = cl::Event();
  }
  // A Mat over user memory (no refcount) is copied: its buffer could be freed before the
  // non-blocking upload reads it.
  staged_ = image.isContinuous() && image.u != nullptr ? image : image.clone();
  const size_t bytes = staged_.total() * staged_.elemSize();
  if (raw_.size() < bytes) raw_ = DeviceBuffer<uint8_t>(runtime_->context(), bytes);
  auto& queue = queue_;
  NESS_CL_CHECK(queue.enqueueWriteBuffer(
                    raw_.buffer(), CL_FALSE, 0, bytes, staged_.data, nullptr, &upload_event_),
                "clEnqueueWriteBuffer",
                "raw image");

  cl::Kernel& grey = GreyKernel(image.depth(), image.channels());
  const int in_step = image.cols * image.channels();  // elements
  SetArgs(grey, raw_, in_step, image.cols, image.rows, grey_, grey_layout_.pitch);
  Launch(queue,
         grey,
         cl::NDRange(grey_layout_.pitch / kCols,
                     RoundUp(image.rows + 2 * kGreyPad, kGreyRows) / kGreyRows),
         OneItemGroupsOnCpu(runtime_->is_cpu()),
         timer);

  SetArgs(score_kernel_,
          grey_,
          grey_layout_.pitch,
          score_,
          score_layout_.pitch,
          score_layout_.pad,
          image.cols,
          image.rows,
          config_.harris_k);
  Launch(queue,
         score_kernel_,
         cl::NDRange(RoundUp(image.cols, kCols) / kCols,
                     RoundUp(image.rows, config_.score_rows) / config_.score_rows),
         OneItemGroupsOnCpu(runtime_->is_cpu()),
         timer);
}

void ShiTomasiPipeline::EnqueueNms(int border, float threshold, KernelTimer* timer) {
  if (grey_layout_.width == 0) throw InvalidArgument("ShiTomasiPipeline: ComputeMaps first");
  if (border < 0) throw InvalidArgument("ShiTomasiPipeline: border must be >= 0");
  auto& queue = queue_;
  count_.Fill(queue, 0u);
  const uint32_t capacity = static_cast<uint32_t>(capacity_);
  SetArgs(nms_kernel_,
          score_,
          score_layout_.pitch,
          width(),
          height(),
          border,
          threshold,
          candidates_,
          count_,
          capacity,
          config_.subpixel_min_det,
          config_.subpixel_min_rel_det);
  Launch(queue,
         nms_kernel_,
         cl::NDRange(RoundUp(width(), kCols) / kCols,
                     RoundUp(height(), config_.score_rows) / config_.score_rows),
         OneItemGroupsOnCpu(runtime_->is_cpu()),
         timer);
  NESS_CL_CHECK(
      queue.enqueueReadBuffer(
          count_.buffer(), CL_FALSE, 0, sizeof(uint32_t), &pending_count_, nullptr, &count_event_),
      "clEnqueueReadBuffer",
      "count");
}

std::vector<CandidateRecord> ShiTomasiPipeline::FinishNms() {
  const uint32_t count = RunNmsWait();
  std::vector<CandidateRecord> records(count);
  candidates_.Read(queue_, records.data(), count);
  return records;
}

uint32_t ShiTomasiPipeline::RunNms(int border, float threshold, KernelTimer* timer) {
  EnqueueNms(border, threshold, timer);
  return RunNmsWait();
}

uint32_t ShiTomasiPipeline::RunNmsWait() {
  if (!count_event_()) throw InvalidArgument("ShiTomasiPipeline: EnqueueNms first");
  NESS_CL_CHECK(count_event_.wait(), "clWaitForEvents", "count");
  count_event_ = cl::Event();
  const uint32_t count = pending_count_;
  const uint32_t capacity = static_cast<uint32_t>(capacity_);
  if (count > capacity)
    throw DeviceError("detector_nms produced more candidates than the proven bound", 0, "nms");
  last_count_ = count;
  return count;
}

std::vector<CandidateRecord> ShiTomasiPipeline::NmsRecords(int border,
                                                           float threshold,
                                                           KernelTimer* timer) {
  const uint32_t count = RunNms(border, threshold, timer);
  std::vector<CandidateRecord> records(count);
  candidates_.Read(queue_, records.data(), count);
  return records;
}

std::vector<CandidateRecord> ShiTomasiPipeline::TopKRecordsOnDevice(int k,
                                                                    int border,
                                                                    float threshold,
                                                                    KernelTimer* timer) {
  const uint32_t count = RunNms(border, threshold, timer);
  const size_t keep = k < 0 ? count : std::min<size_t>(count, static_cast<size_t>(k));
  std::vector<CandidateRecord> out(keep);
  if (keep == 0) return out;
  auto& queue = queue_;
  size_t n = 1;
  while (n < count) n <<= 1;
  if (n < 2) {
    candidates_.Read(queue, out.data(), keep);
    return out;
  }
  if (sorted_.size() < n) sorted_ = DeviceBuffer<CandidateRecord>(runtime_->context(), n);
  if (!bitonic_kernel_())
    bitonic_kernel_ = runtime_->GetKernel("detector/select.cl", "detector_bitonic_step", "");
  NESS_CL_CHECK(queue.enqueueCopyBuffer(
                    candidates_.buffer(), sorted_.buffer(), 0, 0, count * sizeof(CandidateRecord)),
                "clEnqueueCopyBuffer",
                "sorted");
  if (n > count) {
    const float neg_inf = -std::numeric_limits<float>::infinity();
    uint32_t neg_inf_bits;
    std::memcpy(&neg_inf_bits, &neg_inf, sizeof(neg_inf_bits));
    const CandidateRecord sentinel{neg_inf_bits, 0xffffffffu, 0u, 0u};
    NESS_CL_CHECK(queue.enqueueFillBuffer(sorted_.buffer(),
                                          sentinel,
                                          count * sizeof(CandidateRecord),
                                          (n - count) * sizeof(CandidateRecord)),
                  "clEnqueueFillBuffer",
                  "sorted");
  }
  constexpr uint32_t kPairs = 16;  // PAIRS in select.cl
  const uint32_t half_n = static_cast<uint32_t>(n / 2);
  const cl::NDRange global((half_n + kPairs - 1) / kPairs);
  for (uint32_t kk = 2; kk <= n; kk <<= 1)
    for (uint32_t j = kk >> 1; j > 0; j >>= 1) {
      SetArgs(bitonic_kernel_, sorted_, half_n, kk, j);
      Launch(queue, bitonic_kernel_, global, cl::NullRange, timer);
    }
  sorted_.Read(queue, out.data(), keep);
  return out;
}

Candidate ShiTomasiPipeline::ToCandidate(const CandidateRecord& r) const {
  Candidate c;
  c.x = static_cast<int>(r.index % static_cast<uint32_t>(width()));
  c.y = static_cast<int>(r.index / static_cast<uint32_t>(width()));
  c.score = BitsToFloat(r.score_bits);
  c.dx = BitsToFloat(r.dx_bits);
  c.dy = BitsToFloat(r.dy_bits);
  return c;
}

std::vector<Candidate> ShiTomasiPipeline::Candidates(int border,
                                                     float threshold,
                                                     KernelTimer* timer) {
  return TopK(-1, border, threshold, timer);
}

std::vector<Candidate> ShiTomasiPipeline::TopK(int k,
                                               int border,
                                               float threshold,
                                               KernelTimer* timer) {
  auto records = NmsRecords(border, threshold, timer);
  SelectTopK(&records, k);
  std::vector<Candidate> out;
  out.reserve(records.size());
  for (const auto& r : records) out.push_back(ToCandidate(r));
  return out;
}

cv::Mat ShiTomasiPipeline::GreyToHost() {
  cv::Mat out(grey_layout_.height, grey_layout_.width, CV_32FC1);
  CopyPaddedRect(queue_, grey_, grey_layout_, &out, CopyDirection::kToHost);
  return out;
}
cv::Mat ShiTomasiPipeline::ScoreToHost() {
  cv::Mat out(score_layout_.height, score_layout_.width, CV_32FC1);
  CopyPaddedRect(queue_, score_, score_layout_, &out, CopyDirection::kToHost);
  return out;
}

NmsCandidates ComputeShiTomasiCandidates(ShiTomasiPipeline& pipeline,
                                         const cv::Mat& image,
                                         int border,
                                         float threshold) {
  pipeline.ComputeMaps(image);
  NmsCandidates out;
  out.candidates = pipeline.Candidates(border, threshold);
  out.grey = pipeline.GreyToHost();
  return out;
}

}  // namespace ness::host
