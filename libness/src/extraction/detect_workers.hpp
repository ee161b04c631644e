// SPDX-License-Identifier: MIT
// The detecting stage of RunExtraction (ness/extraction.hpp): one thread per ExtractionWorker
// (one detector and its device queue each) takes the next job in input order from the decode
// queue, detects and describes, and leaves the result in a slot indexed by job for the writer,
// which takes them in input order. Workers start a job only within `ahead` jobs of the one the
// writer waits for (docs/extraction.md section Several devices), which bounds memory and, with
// ahead = 0, keeps one worker in step with the writer.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ness/extraction.hpp"

#include "libness/src/extraction/decode_queue.hpp"

namespace ness::internal {

// One job's result.
struct Detected {
  cv::Mat image;                 // decoded (drawings)
  ImageFeatures features;        // keypoints, descriptors, size; name set
  cv::Mat score_map;             // when keep_maps
  cv::Mat ness_map;              // ness-st, when keep_maps
  std::string error;             // "<path>: reason": decoding, detection or description failed
  std::exception_ptr exception;  // anything else a worker met (rethrown by the writer)
  double decode_seconds = 0;
};

class DetectWorkers {
 public:
  // Starts one thread per worker; throws ness::Error when the system refuses one (after
  // stopping the ones started). `queue`, `jobs` and `cancel` must outlive this.
  DetectWorkers(const std::vector<const ImageEntry*>& jobs,
                DecodeQueue& queue,
                const std::vector<ExtractionWorker>& workers,
                bool keep_maps,
                size_t ahead,
                const std::atomic<bool>* cancel);
  ~DetectWorkers();
  DetectWorkers(const DetectWorkers&) = delete;
  DetectWorkers& operator=(const DetectWorkers&) = delete;

  // The result of job `index` (blocks until ready). Call with increasing indices; the workers
  // may then start jobs up to index + ahead.
  Detected Take(size_t index);

  // Lets the running jobs finish, starts no more, joins the threads (idempotent).
  void Stop();

  // Each worker's figures, in the order given; complete after Stop().
  const std::vector<ExtractionWorkerSummary>& summaries() const { return summaries_; }

 private:
  void Work(size_t worker);
  Detected Run(size_t worker, size_t job);

  const std::vector<const ImageEntry*>& jobs_;
  DecodeQueue& queue_;
  const std::vector<ExtractionWorker>& workers_;
  const bool keep_maps_;
  const size_t ahead_;
  const std::atomic<bool>* cancel_;
  std::vector<ExtractionWorkerSummary> summaries_;  // entry w written by thread w only
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<size_t, Detected> done_;
  size_t next_ = 0;    // the next job to start
  size_t wanted_ = 0;  // one past the job the writer waits for
  size_t limit_ = 0;   // jobs below it may start
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
};

}  // namespace ness::internal
