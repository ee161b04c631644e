// SPDX-License-Identifier: MIT
// The ranks of a data-parallel training run as the U-Net engine sees them (docs/training.md,
// section "Data-parallel training"): one blocking all-gather in rank order, from which the
// engine builds everything it exchanges (BatchNorm row partials, image counts, gradients, the
// loss). Every rank sees the same gathered bytes, so sums taken over them in rank order are the
// same on every rank and the ranks' parameters stay identical. Implementations: MPI
// (libness/src/training/mpi_collective, -DNESS_MPI=ON) and threads of one process (tests).
#pragma once

#include <cstddef>
#include <cstring>
#include <string>
#include <vector>

#include "ness/error.hpp"

namespace ness::host::nn {

class Collective {
 public:
  virtual ~Collective() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // Every rank calls this with its own bytes (sizes may differ between ranks); returns every
  // rank's bytes in rank order, identical on all ranks. Blocks until all ranks have called it.
  // Throws CollectiveError when the exchange fails.
  virtual std::vector<std::vector<unsigned char>> AllGather(const void* data, size_t bytes) = 0;
  // Ends every rank at once after an error on this one (a rank that throws alone would leave the
  // others waiting in AllGather forever). Does not return.
  [[noreturn]] virtual void Abort(int exit_code) = 0;

  // Bytes this rank has sent and received through AllGather so far (for the scaling figures).
  size_t bytes_sent = 0, bytes_received = 0;
};

// Concatenation of every rank's values in rank order.
template <typename T>
std::vector<T> GatherValues(Collective& c, const T* values, size_t count) {
  std::vector<T> all;
  for (const auto& part : c.AllGather(values, count * sizeof(T))) {
    if (part.size() % sizeof(T) != 0)
      throw CollectiveError("Collective: a rank sent " + std::to_string(part.size()) +
                            " bytes, not a whole number of values");
    const size_t old = all.size();
    all.resize(old + part.size() / sizeof(T));
    if (!part.empty()) std::memcpy(all.data() + old, part.data(), part.size());
  }
  return all;
}

// Element-wise sum over the ranks, added in rank order (the same bits on every rank). Every rank
// must pass the same count.
template <typename T>
std::vector<T> SumInRankOrder(Collective& c, const std::vector<T>& values) {
  const std::vector<T> all = GatherValues(c, values.data(), values.size());
  if (all.size() != values.size() * size_t(c.size()))
    throw CollectiveError("Collective: ranks summed arrays of different sizes");
  std::vector<T> sum(values.size(), T(0));
  for (int r = 0; r < c.size(); ++r)
    for (size_t i = 0; i < values.size(); ++i) sum[i] += all[size_t(r) * values.size() + i];
  return sum;
}

// The sum of one value per rank, in rank order.
template <typename T>
T SumOverRanks(Collective& c, T value) {
  return SumInRankOrder(c, std::vector<T>{value})[0];
}

}  // namespace ness::host::nn
