// SPDX-License-Identifier: MIT
// Internal: deterministic sampling for `ness make-lists` (see list_sampling.hpp).
#include "libness/src/eval/pose/list_sampling.hpp"

#include <numeric>

namespace ness::pose_internal {

ListRng::ListRng(uint64_t seed, const std::string& stream) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a offset basis
  auto mix = [&h](unsigned char c) {
    h ^= c;
    h *= 1099511628211ull;
  };
  for (int k = 0; k < 8; ++k) mix(static_cast<unsigned char>(seed >> (8 * k)));
  for (char c : stream) mix(static_cast<unsigned char>(c));
  state_ = h;
}

uint64_t ListRng::Next() {
  uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

uint64_t ListRng::Below(uint64_t n) {
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;  // draws >= limit would bias the modulo
  uint64_t x;
  do {
    x = Next();
  } while (x >= limit);
  return x % n;
}

std::vector<size_t> SampleWithoutReplacement(size_t n, size_t k, ListRng* rng) {
  std::vector<size_t> idx(n);
  std::iota(idx.begin(), idx.end(), size_t{0});
  k = std::min(k, n);
  for (size_t i = 0; i < k; ++i) {
    const size_t j = i + static_cast<size_t>(rng->Below(n - i));
    std::swap(idx[i], idx[j]);
  }
  idx.resize(k);
  return idx;
}

}  // namespace ness::pose_internal
