// SPDX-License-Identifier: MIT
// Features of the images of a pose list (ness/eval/pose_eval.hpp ExtractPoseFeatures): threaded
// extraction through the shared HDF5 feature cache of the evaluation (eval/feature_cache.hpp),
// one entry stored per image as soon as it is done, so that a rerun resumes.
#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "ness/error.hpp"
#include "ness/eval/pose_eval.hpp"

#include "base/util/check_options.hpp"
#include "base/util/format.hpp"
#include "libness/src/eval/feature_cache.hpp"

namespace ness {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The cache key: the image path as read, plus the rotation when there is one.
std::string CacheKey(const std::string& path, int rotation) {
  return rotation == 0 ? path : path + "@rot" + std::to_string(rotation);
}

}  // namespace

bool PoseFeatureOptions::Check(std::string* error) const {
  if (!features.Check(error)) return false;
  if (num_threads < 0) {
    if (error) *error = "Invalid PoseFeatureOptions::num_threads: must be >= 0";
    return false;
  }
  return true;
}

PoseFeatureSet ExtractPoseFeatures(const std::vector<PoseImage>& images,
                                   const PoseFeatureOptions& options) {
  util::ThrowIfInvalid(options);
  const double start = Now();
  PoseFeatureSet out;
  out.features.resize(images.size());
  out.extract_seconds.assign(images.size(), 0.0);
  std::vector<std::string> paths, keys;
  for (const auto& im : images) {
    paths.push_back((std::filesystem::path(options.root) / im.path).string());
    keys.push_back(CacheKey(paths.back(), im.rotation));
  }
  std::unique_ptr<eval::FeatureCache> cache;
  std::vector<size_t> todo;
  if (!options.cache_path.empty()) {
    cache = std::make_unique<eval::FeatureCache>(options.cache_path,
                                                 eval::FeatureSignature(options.features));
  }
  for (size_t i = 0; i < images.size(); ++i) {
    if (cache && cache->Load(keys[i], &out.features[i])) {
      ++out.cache_hits;
    } else {
      todo.push_back(i);
    }
  }
  if (options.progress && cache) {
    options.progress(
        util::Format("[ness eval] feature cache %s: %d of %zu images cached, %zu to extract",
                     options.cache_path.c_str(),
                     out.cache_hits,
                     images.size(),
                     todo.size()));
  }
  const int hw = static_cast<int>(std::thread::hardware_concurrency());
  const int threads =
      std::max(1,
               std::min<int>(options.num_threads > 0 ? options.num_threads : std::max(1, hw),
                             static_cast<int>(todo.size())));
  std::mutex mu;
  std::atomic<size_t> next{0};
  std::string first_error;
  size_t done = 0;
  double last_print = 0;
  // Extractors are created here, one after the other: concurrent OpenCL platform / context
  // creation from several threads is not reliable on every runtime (PoCL 3.1 fails it).
  std::vector<std::unique_ptr<FeatureExtractor>> extractors;
  for (int t = 0; t < threads && !todo.empty(); ++t)
    extractors.push_back(FeatureExtractor::Create(options.features));
  auto worker = [&](int t) {
    try {
      FeatureExtractor* extractor = extractors[t].get();
      for (size_t n; (n = next++) < todo.size();) {
        const size_t i = todo[n];
        cv::Mat img = cv::imread(paths[i], cv::IMREAD_GRAYSCALE);
        if (img.empty()) throw IoError("cannot read image '" + paths[i] + "'");
        const int rot = ((images[i].rotation % 4) + 4) % 4;
        cv::Mat rotated = img;
        for (int k = 0; k < rot; ++k) cv::rotate(rotated, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
        const double t0 = Now();
        Features f = extractor->Extract(rotated);
        const double seconds = Now() - t0;
        for (auto& p : f.points) p = UnrotatePoint(p, rot, img.cols, img.rows);
        f.width = img.cols;
        f.height = img.rows;
        std::lock_guard<std::mutex> lock(mu);
        if (cache) cache->Store(keys[i], f);
        out.features[i] = std::move(f);
        out.extract_seconds[i] = seconds;
        ++out.extracted;
        ++done;
        const double now = Now();
        if (options.progress && (now - last_print > 2.0 || done == todo.size())) {
          last_print = now;
          options.progress(util::Format(
              "[ness eval] features %zu/%zu extracted (%.1f s)", done, todo.size(), now - start));
        }
      }
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mu);
      if (first_error.empty()) first_error = e.what();
      next = todo.size();  // stop early; what is stored stays for the rerun
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < static_cast<int>(extractors.size()); ++t) pool.emplace_back(worker, t);
  if (!todo.empty()) worker(0);
  for (auto& th : pool) th.join();
  out.wall_seconds = Now() - start;
  if (!first_error.empty()) throw IoError("feature extraction failed: " + first_error);
  return out;
}

}  // namespace ness
