// SPDX-License-Identifier: MIT
// The ranks of a data-parallel run as threads of one process (host::nn::Collective): lets the
// engine's exchange be tested without mpirun, under the sanitizers too. AllGather is a barrier
// that hands every rank the bytes of all of them in rank order.
#pragma once

#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>
#include <vector>

#include "host/nn/collective.hpp"

namespace ness::test {

class ThreadRanks {
 public:
  explicit ThreadRanks(int size) : slots_(size) {
    for (int r = 0; r < size; ++r) ranks_.push_back(std::make_unique<Rank>(this, r));
  }
  host::nn::Collective& rank(int r) { return *ranks_[r]; }
  int size() const { return static_cast<int>(ranks_.size()); }

 private:
  class Rank : public host::nn::Collective {
   public:
    Rank(ThreadRanks* all, int rank) : all_(all), rank_(rank) {}
    int rank() const override { return rank_; }
    int size() const override { return all_->size(); }
    std::vector<std::vector<unsigned char>> AllGather(const void* data, size_t bytes) override {
      std::unique_lock<std::mutex> lock(all_->mutex_);
      const long long generation = all_->generation_;
      const auto* p = static_cast<const unsigned char*>(data);
      all_->slots_[rank_].assign(p, p + bytes);
      bytes_sent += bytes;
      if (++all_->arrived_ == all_->size()) {
        all_->result_ = all_->slots_;
        all_->arrived_ = 0;
        ++all_->generation_;
        all_->cv_.notify_all();
      } else {
        all_->cv_.wait(lock, [&] { return all_->generation_ != generation; });
      }
      for (const auto& s : all_->result_) bytes_received += s.size();
      bytes_received -= bytes;
      return all_->result_;
    }
    [[noreturn]] void Abort(int) override { std::abort(); }

   private:
    ThreadRanks* all_;
    int rank_;
  };

  std::vector<std::unique_ptr<Rank>> ranks_;
  std::mutex mutex_;
  std::condition_variable cv_;
  int arrived_ = 0;
  long long generation_ = 0;
  std::vector<std::vector<unsigned char>> slots_, result_;
};

}  // namespace ness::test
