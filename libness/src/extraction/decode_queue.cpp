// SPDX-License-Identifier: MIT
// DecodeQueue: decoder threads claiming jobs in input order, bounded by the highest job taken.
#include "libness/src/extraction/decode_queue.hpp"

#include <algorithm>
#include <chrono>
#include <exception>
#include <system_error>

#include "ness/error.hpp"

namespace ness::internal {

DecodeQueue::DecodeQueue(const std::vector<const ImageEntry*>& jobs,
                         int threads,
                         int capacity,
                         const ImageLoadOptions& load)
    : jobs_(jobs), capacity_(static_cast<size_t>(capacity)), load_(load) {
  try {
    for (int t = 0; t < threads; ++t) workers_.emplace_back([this] { Work(); });
  } catch (const std::system_error& e) {
    // The system refused a thread (memory or process limits): stop the ones started, then
    // report it (a joinable std::thread destroyed during unwinding would call terminate).
    const size_t started = workers_.size();
    Stop();
    throw Error("cannot start " + std::to_string(threads) + " image decoding threads (" +
                std::to_string(started) + " started): " + e.what() +
                "; use fewer --threads or raise the memory / process limits");
  }
}

DecodeQueue::~DecodeQueue() { Stop(); }

void DecodeQueue::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& w : workers_) w.join();
  workers_.clear();
}

Decoded DecodeQueue::Take(size_t index) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return ready_.count(index) > 0; });
  Decoded d = std::move(ready_[index]);
  ready_.erase(index);
  consumed_ = std::max(consumed_, index + 1);
  cv_.notify_all();
  return d;
}

void DecodeQueue::Work() {
  for (;;) {
    size_t index;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock,
               [&] { return stop_ || next_ >= jobs_.size() || next_ < consumed_ + capacity_; });
      if (stop_ || next_ >= jobs_.size()) return;
      index = next_++;
    }
    Decoded d;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      d.image = LoadImage(jobs_[index]->path, load_);
    } catch (const Error& e) {
      d.error = e.what();
    } catch (const std::exception& e) {
      d.error = jobs_[index]->path + ": " + e.what();
    }
    d.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ready_[index] = std::move(d);
    }
    cv_.notify_all();
  }
}

}  // namespace ness::internal
