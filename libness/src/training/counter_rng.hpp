// SPDX-License-Identifier: MIT
// Counter-based random numbers for training: every random choice is a pure function of
// (seed, stream, counters), so the order of batches, the crops and the homographies depend only
// on the seed and the iteration, never on thread timing, and a run's complete RNG state is its
// seed plus its iteration (what the checkpoint stores). SplitMix64 mixing; portable (no
// std::*_distribution, whose output differs between standard libraries).
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

namespace ness::training {

// Independent streams of one seed.
enum class RngStream : uint64_t {
  kOrder = 1,        // per-epoch permutation of the image list
  kCrop = 2,         // crop position of one sample
  kHomography = 3,   // the stability score's homographies of one iteration
  kInit = 4,         // network initialisation
  kPhotometric = 5,  // photometric augmentation of one sample
};

inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// A 64-bit key for (seed, stream, a, b): the seed of one generator.
inline uint64_t DeriveSeed(uint64_t seed, RngStream stream, uint64_t a, uint64_t b = 0) {
  uint64_t h = SplitMix64(seed ^ 0x6e6573735f747261ull);
  h = SplitMix64(h ^ static_cast<uint64_t>(stream));
  h = SplitMix64(h ^ a);
  return SplitMix64(h ^ b);
}

// A small generator (SplitMix64 sequence). Its whole state is one uint64.
class CounterRng {
 public:
  explicit CounterRng(uint64_t state) : state_(state) {}
  uint64_t state() const { return state_; }
  uint64_t Next() {
    state_ += 0x9e3779b97f4a7c15ull;
    uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  // Uniform integer in [0, n), n >= 1, without modulo bias (rejection).
  uint64_t Below(uint64_t n) {
    if (n <= 1) return 0;
    const uint64_t limit = ~uint64_t{0} - (~uint64_t{0} % n);
    uint64_t r;
    do {
      r = Next();
    } while (r >= limit);
    return r % n;
  }

 private:
  uint64_t state_;
};

// Fisher-Yates permutation of [0, n).
inline std::vector<int> Permutation(int n, CounterRng& rng) {
  std::vector<int> p(n);
  for (int i = 0; i < n; ++i) p[i] = i;
  for (int i = n - 1; i > 0; --i) std::swap(p[i], p[rng.Below(uint64_t(i) + 1)]);
  return p;
}

}  // namespace ness::training
