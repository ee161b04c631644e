// SPDX-License-Identifier: MIT
// Internal: the deterministic sampler of `ness make-lists`: SplitMix64 seeded by a hash of (seed,
// dataset, scene, interval), unbiased bounded draws and a partial Fisher-Yates shuffle, all
// specified here (no std:: distributions, whose output differs between standard libraries).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ness::pose_internal {

class ListRng {
 public:
  // Seeded by FNV-1a over the seed bytes and `stream` (e.g. "megadepth/0015").
  ListRng(uint64_t seed, const std::string& stream);
  uint64_t Next();             // SplitMix64
  uint64_t Below(uint64_t n);  // uniform in [0, n), n >= 1, by rejection

 private:
  uint64_t state_;
};

// k distinct elements of `items` (all of them, in a shuffled order, when k >= size), drawn by a
// partial Fisher-Yates shuffle.
std::vector<size_t> SampleWithoutReplacement(size_t n, size_t k, ListRng* rng);

}  // namespace ness::pose_internal
