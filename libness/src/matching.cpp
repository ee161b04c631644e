// SPDX-License-Identifier: MIT
// Mutual nearest-neighbour matching with a two-sided Lowe ratio (ness/matching.hpp): exact L2
// search with a FLANN linear index, queries split over std::threads. FLANN's L2 distances are
// SQUARED: they are sqrt'ed once after the search, and the ratio test and the reported
// distances use the true distances.
#include "ness/matching.hpp"

#include <algorithm>
#include <cmath>
#include <flann/flann.hpp>
#include <limits>
#include <sstream>
#include <thread>

#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "base/util/parallel_for.hpp"

namespace ness {
namespace {

int ResolveThreads(int requested, int work_items) {
  const int n = util::ResolveThreadCount(requested);
  // Below ~64 queries per thread, thread start-up costs more than it saves.
  return std::max(1, std::min(n, work_items / 64));
}

void CheckDescriptors(const cv::Mat& m, const char* what) {
  if (m.empty()) return;
  if (m.type() != CV_32FC1 || m.dims != 2) {
    std::ostringstream msg;
    msg << "MatchDescriptors: " << what
        << " must be a 2-D CV_32FC1 matrix (one descriptor per row)";
    throw InvalidArgument(msg.str());
  }
}

// Squared-distance 2-NN of every row of `query` among the rows of `reference`.
void SearchSquared(const cv::Mat& query,
                   const cv::Mat& reference,
                   int num_threads,
                   std::vector<int>* idx,
                   std::vector<float>* sq) {
  const int nq = query.rows;
  const int nr = reference.rows;
  const int dim = reference.cols;
  const int k = std::min(2, nr);
  // Contiguous copies: FLANN takes a pointer and a row stride in elements.
  cv::Mat ref = reference.isContinuous() ? reference : reference.clone();
  cv::Mat qry = query.isContinuous() ? query : query.clone();
  flann::Matrix<float> ref_m(ref.ptr<float>(), nr, dim);
  flann::Index<flann::L2<float>> index(ref_m, flann::LinearIndexParams());
  index.buildIndex();
  idx->assign(static_cast<size_t>(nq) * 2, -1);
  sq->assign(static_cast<size_t>(nq) * 2, std::numeric_limits<float>::infinity());
  const int threads = ResolveThreads(num_threads, nq);
  auto work = [&](int begin, int end) {
    if (begin >= end) return;
    const int n = end - begin;
    std::vector<size_t> ind(static_cast<size_t>(n) * k);
    std::vector<float> dst(static_cast<size_t>(n) * k);
    flann::Matrix<float> q(qry.ptr<float>(begin), n, dim);
    flann::Matrix<size_t> ind_m(ind.data(), n, k);
    flann::Matrix<float> dst_m(dst.data(), n, k);
    flann::SearchParams params;
    params.cores = 1;
    params.use_heap = flann::FLANN_False;
    index.knnSearch(q, ind_m, dst_m, k, params);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < k; ++j) {
        (*idx)[2 * (begin + i) + j] = static_cast<int>(ind[i * k + j]);
        (*sq)[2 * (begin + i) + j] = dst[i * k + j];
      }
    }
  };
  if (threads == 1) {
    work(0, nq);
    return;
  }
  const int chunk = (nq + threads - 1) / threads;
  util::ParallelFor(threads, threads, [&](size_t t) {
    const int begin = static_cast<int>(t) * chunk;
    work(std::min(nq, begin), std::min(nq, begin + chunk));
  });
}

}  // namespace

bool MatchOptions::Check(std::string* error) const {
  if (!(ratio > 0) || !std::isfinite(ratio)) {
    if (error) {
      std::ostringstream msg;
      msg << "Invalid MatchOptions::ratio = " << ratio
          << ". Violated constraint: ratio > 0 and finite";
      *error = msg.str();
    }
    return false;
  }
  if (num_threads < 0) {
    if (error) {
      *error = "Invalid MatchOptions::num_threads = " + std::to_string(num_threads) +
               ". Violated constraint: num_threads >= 0";
    }
    return false;
  }
  return true;
}

NeighborPairs FindTwoNearest(const cv::Mat& query, const cv::Mat& reference, int num_threads) {
  CheckDescriptors(query, "query");
  CheckDescriptors(reference, "reference");
  if (reference.empty()) throw InvalidArgument("FindTwoNearest: reference has no rows");
  if (!query.empty() && query.cols != reference.cols) {
    throw InvalidArgument("FindTwoNearest: query has " + std::to_string(query.cols) +
                          " columns, reference " + std::to_string(reference.cols));
  }
  NeighborPairs out;
  if (query.empty()) return out;
  std::vector<int> idx;
  std::vector<float> sq;
  SearchSquared(query, reference, num_threads, &idx, &sq);
  const size_t n = query.rows;
  out.first.resize(n);
  out.second.resize(n);
  out.first_distance.resize(n);
  out.second_distance.resize(n);
  for (size_t i = 0; i < n; ++i) {
    out.first[i] = idx[2 * i];
    out.second[i] = idx[2 * i + 1];
    out.first_distance[i] = std::sqrt(sq[2 * i]);
    out.second_distance[i] = std::sqrt(sq[2 * i + 1]);  // sqrt(inf) = inf
  }
  return out;
}

std::vector<Match> MatchFromNeighbors(const NeighborPairs& nn12,
                                      const NeighborPairs& nn21,
                                      const MatchOptions& options) {
  util::ThrowIfInvalid(options);
  const int n1 = static_cast<int>(nn12.first.size());
  const int n2 = static_cast<int>(nn21.first.size());
  // Strict d1 < r * d2, compared on the (sqrt'ed) distances; d2 = +inf always passes.
  const double r = options.ratio;
  auto passes = [&](const NeighborPairs& nn, int i) {
    if (!options.use_ratio) return true;
    const double d2 = nn.second_distance[i];
    if (std::isinf(d2)) return true;
    return static_cast<double>(nn.first_distance[i]) < r * d2;
  };
  std::vector<Match> matches;
  for (int i = 0; i < n1; ++i) {
    const int j = nn12.first[i];
    if (j < 0) continue;
    if (j >= n2) throw InvalidArgument("MatchFromNeighbors: nn12 refers past the end of nn21");
    if (options.mutual && nn21.first[j] != i) continue;
    if (!passes(nn12, i)) continue;
    if (options.use_ratio && !passes(nn21, j)) continue;
    matches.push_back({i, j, nn12.first_distance[i]});
  }
  return matches;
}

std::vector<Match> MatchDescriptors(const cv::Mat& descriptors1,
                                    const cv::Mat& descriptors2,
                                    const MatchOptions& options) {
  util::ThrowIfInvalid(options);
  CheckDescriptors(descriptors1, "descriptors1");
  CheckDescriptors(descriptors2, "descriptors2");
  if (descriptors1.empty() || descriptors2.empty()) return {};
  if (descriptors1.cols != descriptors2.cols) {
    throw InvalidArgument("MatchDescriptors: descriptors1 has " +
                          std::to_string(descriptors1.cols) + " columns, descriptors2 " +
                          std::to_string(descriptors2.cols));
  }
  const NeighborPairs nn12 = FindTwoNearest(descriptors1, descriptors2, options.num_threads);
  const NeighborPairs nn21 = FindTwoNearest(descriptors2, descriptors1, options.num_threads);
  return MatchFromNeighbors(nn12, nn21, options);
}

}  // namespace ness
