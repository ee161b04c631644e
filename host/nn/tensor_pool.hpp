// SPDX-License-Identifier: MIT
// A pool of device tensors for buffer reuse. Acquire returns, in this order of preference: a
// released tensor of the same shape (as it was: kernels keep its halo 0); else the smallest
// released buffer that holds the shape, zero-filled over the shape's extent (so the zero-halo
// invariant of host/nn/tensor.hpp holds for the new shape); else a new zero-filled buffer, after
// freeing the largest released one (too small for this shape, it would only add to the peak).
// The pool then holds about what the widest point of a pass needs, not one buffer per shape ever
// used (docs/reliability.md, Memory of NeSS-ST). A buffer is only freed once its last Tensor copy
// is gone, so callers drop theirs when they release. Reuse is safe on one
// in-order queue: a later kernel that writes a reused buffer runs after every earlier kernel that
// read it, and a freed buffer stays alive until the kernels that use it have run. Tracks current
// bytes.
#pragma once

#include <algorithm>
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
    const size_t need = BlockedElementCount(n, c, h, w);
    Entry* chosen = Replayed(need);
    if (!chosen) chosen = FreeOfShape(n, c, h, w);
    if (!chosen) chosen = SmallestFreeHolding(need);
    if (!chosen) {
      FreeLargestReleased();
      entries_.push_back({Tensor<T>(context_, *queue_, n, c, h, w), true, next_id_++});
      bytes_ += entries_.back().tensor.elements() * sizeof(T);
      peak_bytes_ = std::max(peak_bytes_, bytes_);
      chosen = &entries_.back();
    } else if (chosen->tensor.n() != n || chosen->tensor.c() != c || chosen->tensor.h() != h ||
               chosen->tensor.w() != w) {
      chosen->tensor = chosen->tensor.Reshaped(*queue_, n, c, h, w);
    }
    chosen->in_use = true;
    Record(chosen->id);
    return chosen->tensor;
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
  // Releases every tensor and starts a pass: the k-th Acquire of a pass is first offered the
  // buffer the k-th Acquire of the previous pass got, so a pass that repeats the previous one
  // (the next forward of the same size) allocates nothing.
  void ReleaseAll() {
    for (auto& e : entries_) e.in_use = false;
    cursor_ = 0;
  }
  // Frees every buffer (the caller must hold no acquired tensor it still uses).
  void Clear() {
    entries_.clear();
    trace_.clear();
    cursor_ = 0;
    bytes_ = 0;
  }
  size_t bytes() const { return bytes_; }
  // The most bytes held at once since construction.
  size_t peak_bytes() const { return peak_bytes_; }
  size_t tensors() const { return entries_.size(); }

 private:
  struct Entry {
    Tensor<T> tensor;
    bool in_use;
    int id;
  };

  // The entry the previous pass gave to this Acquire, when it is free and large enough.
  Entry* Replayed(size_t need) {
    if (cursor_ >= trace_.size()) return nullptr;
    for (auto& e : entries_) {
      if (e.id == trace_[cursor_]) return !e.in_use && e.tensor.elements() >= need ? &e : nullptr;
    }
    return nullptr;
  }
  Entry* FreeOfShape(int n, int c, int h, int w) {
    for (auto& e : entries_) {
      if (!e.in_use && e.tensor.n() == n && e.tensor.c() == c && e.tensor.h() == h &&
          e.tensor.w() == w)
        return &e;
    }
    return nullptr;
  }
  Entry* SmallestFreeHolding(size_t need) {
    Entry* best = nullptr;
    for (auto& e : entries_) {
      if (!e.in_use && e.tensor.elements() >= need &&
          (!best || e.tensor.elements() < best->tensor.elements()))
        best = &e;
    }
    return best;
  }
  void Record(int id) {
    if (cursor_ < trace_.size()) {
      trace_[cursor_] = id;
    } else {
      trace_.push_back(id);
    }
    ++cursor_;
  }
  void FreeLargestReleased() {
    auto largest = entries_.end();
    for (auto it = entries_.begin(); it != entries_.end(); ++it) {
      if (!it->in_use &&
          (largest == entries_.end() || it->tensor.elements() > largest->tensor.elements()))
        largest = it;
    }
    if (largest == entries_.end()) return;
    bytes_ -= largest->tensor.elements() * sizeof(T);
    entries_.erase(largest);
  }

  cl::Context context_;
  cl::CommandQueue* queue_;
  std::vector<Entry> entries_;
  std::vector<int> trace_;  // entry ids by Acquire index of the last pass
  size_t cursor_ = 0;
  int next_id_ = 0;
  size_t bytes_ = 0;
  size_t peak_bytes_ = 0;
};

}  // namespace ness::host::nn
