// SPDX-License-Identifier: MIT
// DetectWorkers: per-device detection threads over the shared decode queue, results by job.
#include "libness/src/extraction/detect_workers.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <system_error>

#include "ness/error.hpp"

namespace ness::internal {

namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

DetectWorkers::DetectWorkers(const std::vector<const ImageEntry*>& jobs,
                             DecodeQueue& queue,
                             const std::vector<ExtractionWorker>& workers,
                             bool keep_maps,
                             size_t ahead,
                             const std::atomic<bool>* cancel)
    : jobs_(jobs),
      queue_(queue),
      workers_(workers),
      keep_maps_(keep_maps),
      ahead_(ahead),
      cancel_(cancel),
      summaries_(workers.size()) {
  for (size_t w = 0; w < workers.size(); ++w) summaries_[w].name = workers[w].name;
  try {
    for (size_t w = 0; w < workers.size(); ++w) threads_.emplace_back([this, w] { Work(w); });
  } catch (const std::system_error& e) {
    const size_t started = threads_.size();
    Stop();
    throw Error("cannot start " + std::to_string(workers.size()) + " detection threads (" +
                std::to_string(started) + " started): " + e.what() +
                "; use fewer devices or raise the memory / process limits");
  }
}

DetectWorkers::~DetectWorkers() { Stop(); }

void DetectWorkers::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_) t.join();
  threads_.clear();
}

Detected DetectWorkers::Take(size_t index) {
  std::unique_lock<std::mutex> lock(mutex_);
  wanted_ = std::max(wanted_, index + 1);
  limit_ = std::max(limit_, index + 1 + ahead_);
  cv_.notify_all();
  cv_.wait(lock, [&] { return done_.count(index) > 0; });
  Detected d = std::move(done_[index]);
  done_.erase(index);
  return d;
}

void DetectWorkers::Work(size_t worker) {
  for (;;) {
    size_t job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      // After a cancel only the job the writer already waits for starts (it would wait for
      // ever otherwise); the writer stops at its next image.
      auto may_start = [&] {
        return next_ < limit_ && (!(cancel_ && cancel_->load()) || next_ < wanted_);
      };
      cv_.wait(lock, [&] { return stop_ || next_ >= jobs_.size() || may_start(); });
      if (stop_ || next_ >= jobs_.size()) return;
      job = next_++;
    }
    Detected d = Run(worker, job);
    if (stop_) return;  // the writer stopped before this job: nobody takes it
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_[job] = std::move(d);
    }
    cv_.notify_all();
  }
}

Detected DetectWorkers::Run(size_t worker, size_t job) {
  const ExtractionWorker& w = workers_[worker];
  ExtractionWorkerSummary& figures = summaries_[worker];
  const ImageEntry& entry = *jobs_[job];
  Detected d;
  try {
    auto t0 = std::chrono::steady_clock::now();
    Decoded decoded = queue_.Take(job);
    figures.wait += SecondsSince(t0);
    d.decode_seconds = decoded.seconds;
    if (!decoded.error.empty()) {
      d.error = std::move(decoded.error);
      return d;
    }
    if (stop_) return d;
    ++figures.images;
    try {
      t0 = std::chrono::steady_clock::now();
      Detection detection = w.detect(decoded.image, keep_maps_);
      figures.detect += SecondsSince(t0);
      ImageFeatures& features = d.features;
      features.name = entry.name;
      features.width = decoded.image.cols;
      features.height = decoded.image.rows;
      features.keypoints = std::move(detection.keypoints);
      for (const auto& k : features.keypoints) {
        if (!std::isnan(k.stability)) features.has_stability = true;
      }
      d.score_map = std::move(detection.score_map);
      d.ness_map = std::move(detection.ness_map);
      t0 = std::chrono::steady_clock::now();
      if (w.describe) w.describe(decoded.image, &features);
      figures.describe += SecondsSince(t0);
      d.image = std::move(decoded.image);
    } catch (const Error& e) {
      ++figures.failed;
      d.error = entry.path + ": " + e.what();
    } catch (const cv::Exception& e) {
      ++figures.failed;
      d.error = entry.path + ": OpenCV error: " + e.what();
    }
  } catch (...) {
    d.exception = std::current_exception();
  }
  return d;
}

}  // namespace ness::internal
