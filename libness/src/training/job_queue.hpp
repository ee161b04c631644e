// SPDX-License-Identifier: MIT
// A bounded, thread-safe FIFO connecting the stages of the training pipeline (after COLMAP's
// JobQueue): Push blocks while the queue is full, Pop blocks while it is empty, and after Stop()
// every blocked or later Push returns false and every Pop returns an invalid Job.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <optional>
#include <utility>

namespace ness::training {

// The result of JobQueue::Pop: a value, or nothing once the queue was stopped.
template <typename T>
class Job {
 public:
  Job() = default;
  explicit Job(T value) : value_(std::move(value)) {}
  bool IsValid() const { return value_.has_value(); }
  T& Data() { return *value_; }

 private:
  std::optional<T> value_;
};

template <typename T>
class JobQueue {
 public:
  // capacity >= 1: the most values held at once.
  explicit JobQueue(size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}

  size_t capacity() const { return capacity_; }
  size_t Size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return jobs_.size();
  }

  // Blocks while full. Returns false (and drops the value) once Stop() was called.
  bool Push(T value) {
    std::unique_lock<std::mutex> lock(mutex_);
    push_cv_.wait(lock, [&] { return stopped_ || jobs_.size() < capacity_; });
    if (stopped_) return false;
    jobs_.push_back(std::move(value));
    pop_cv_.notify_one();
    return true;
  }

  // Blocks while empty. Returns an invalid Job once Stop() was called (values still queued at
  // that moment are discarded).
  Job<T> Pop() {
    std::unique_lock<std::mutex> lock(mutex_);
    pop_cv_.wait(lock, [&] { return stopped_ || !jobs_.empty(); });
    if (stopped_) return Job<T>();
    Job<T> job(std::move(jobs_.front()));
    jobs_.pop_front();
    push_cv_.notify_one();
    return job;
  }

  // Wakes every waiter; Push and Pop fail from now on. Idempotent.
  void Stop() {
    std::lock_guard<std::mutex> lock(mutex_);
    stopped_ = true;
    jobs_.clear();
    push_cv_.notify_all();
    pop_cv_.notify_all();
  }
  bool stopped() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stopped_;
  }

 private:
  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable push_cv_;
  std::condition_variable pop_cv_;
  std::deque<T> jobs_;
  bool stopped_ = false;
};

}  // namespace ness::training
