// SPDX-License-Identifier: MIT
// The decoding stage of RunExtraction (ness/extraction.hpp): N threads decode the jobs in input
// order into slots indexed by job, at most `capacity` ahead of the ones taken, so that memory
// stays bounded whatever the decoders' speed.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <thread>
#include <vector>

#include "ness/image_input.hpp"

namespace ness::internal {

struct Decoded {
  cv::Mat image;
  std::string error;   // "<path>: reason" when decoding failed
  double seconds = 0;  // spent reading and decoding it
};

class DecodeQueue {
 public:
  // Starts `threads` decoders; throws ness::Error when the system refuses one (after stopping
  // the ones started).
  DecodeQueue(const std::vector<const ImageEntry*>& jobs,
              int threads,
              int capacity,
              const ImageLoadOptions& load);
  ~DecodeQueue();
  DecodeQueue(const DecodeQueue&) = delete;
  DecodeQueue& operator=(const DecodeQueue&) = delete;

  // Stops and joins the decoders (idempotent).
  void Stop();

  // The decoded job `index` (blocks until ready). Every job is taken at most once; several
  // threads may take jobs, in about increasing order (the decoders stay `capacity` ahead of
  // the highest job taken).
  Decoded Take(size_t index);

 private:
  void Work();

  const std::vector<const ImageEntry*>& jobs_;
  const size_t capacity_;
  const ImageLoadOptions load_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<size_t, Decoded> ready_;
  size_t next_ = 0;
  size_t consumed_ = 0;  // one past the highest job taken
  bool stop_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace ness::internal
