// SPDX-License-Identifier: MIT
// A pool of device tensors for buffer reuse: Acquire returns a released tensor of the same
// shape when there is one, else allocates (zero-filled, so the zero-halo invariant of
// host/nn/tensor.hpp holds). Reuse is safe on one in-order queue: a later kernel that writes a
// reused buffer runs after every earlier kernel that read it. Tracks current and peak bytes.
#pragma once

#include <cstddef>
#include <vector>

#include "host/nn/tensor.hpp"

namespace ness::host::nn {

template <typename T>
class TensorPool {
 public:
  TensorPool(const cl::Context& context, cl::CommandQueue& queue)
      : context_(context), queue_(&queue) {}

  Tensor<T> Acquire(int n, int c, int h, int w) {
    for (auto& e : entries_) {
      if (!e.in_use && e.tensor.n() == n && e.tensor.c() == c && e.tensor.h() == h &&
          e.tensor.w() == w) {
        e.in_use = true;
        return e.tensor;
      }
    }
    Tensor<T> t(context_, *queue_, n, c, h, w);
    entries_.push_back({t, true});
    bytes_ += t.elements() * sizeof(T);
    return t;
  }

  // Returns a tensor obtained from Acquire to the pool (no-op for a null tensor).
  void Release(const Tensor<T>& t) {
    if (t.elements() == 0) return;
    for (auto& e : entries_) {
      if (e.tensor.view().buffer() == t.view().buffer()) {
        e.in_use = false;
        return;
      }
    }
  }
  void ReleaseAll() {
    for (auto& e : entries_) e.in_use = false;
  }
  // Frees every buffer (the caller must hold no acquired tensor it still uses).
  void Clear() {
    entries_.clear();
    bytes_ = 0;
  }
  size_t bytes() const { return bytes_; }
  size_t tensors() const { return entries_.size(); }

 private:
  struct Entry {
    Tensor<T> tensor;
    bool in_use;
  };
  cl::Context context_;
  cl::CommandQueue* queue_;
  std::vector<Entry> entries_;
  size_t bytes_ = 0;
};

}  // namespace ness::host::nn
