// SPDX-License-Identifier: MIT
// The training batch scheduler: ordered, bounded, deterministic prefetching of random crops
// (see batch_scheduler.hpp for the threading contract and the determinism rule).
#include "libness/src/training/batch_scheduler.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <new>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "libness/src/training/counter_rng.hpp"

namespace ness::training {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

bool BatchSchedulerOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = "Invalid BatchSchedulerOptions::" + what;
    return false;
  };
  if (crop_size < 1) return fail("crop_size = " + std::to_string(crop_size) + " (must be >= 1)");
  if (batch_size < 1) return fail("batch_size = " + std::to_string(batch_size) + " (must be >= 1)");
  if (num_workers < 1) {
    return fail("num_workers = " + std::to_string(num_workers) + " (must be >= 1)");
  }
  if (queue_capacity < 1) {
    return fail("queue_capacity = " + std::to_string(queue_capacity) + " (must be >= 1)");
  }
  if (first_iteration < 0) return fail("first_iteration < 0");
  if (slice_first < 0 || slice_count < -1 || slice_count == 0 ||
      slice_first + SliceCount() > batch_size)
    return fail("slice_first / slice_count: [" + std::to_string(slice_first) + ", " +
                std::to_string(slice_first + SliceCount()) +
                ") is not a non-empty part of a "
                "batch of " +
                std::to_string(batch_size));
  if (!(photometric >= 0 && photometric <= 1)) {
    return fail("photometric = " + std::to_string(photometric) + " (must be in [0, 1])");
  }
  if (end_iteration >= 0 && end_iteration < first_iteration) {
    return fail("end_iteration < first_iteration");
  }
  return true;
}

BatchScheduler::BatchScheduler(std::vector<std::string> images,
                               const BatchSchedulerOptions& options)
    : images_(std::move(images)),
      options_(options),
      queue_(static_cast<size_t>(options.queue_capacity > 0 ? options.queue_capacity : 1)),
      next_claim_(options.first_iteration),
      next_push_(options.first_iteration),
      next_pop_(options.first_iteration) {
  util::ThrowIfInvalid(options_);
  if (images_.empty()) throw InvalidArgument("BatchScheduler: the image list is empty");
  for (int w = 0; w < options_.num_workers; ++w) workers_.emplace_back([this] { WorkerLoop(); });
}

BatchScheduler::~BatchScheduler() { Stop(); }

void BatchScheduler::Stop() {
  {
    std::lock_guard<std::mutex> lock(order_mutex_);
    stopped_ = true;
  }
  order_cv_.notify_all();
  queue_.Stop();
  for (auto& t : workers_) {
    if (t.joinable()) t.join();
  }
}

std::shared_ptr<const std::vector<int>> BatchScheduler::EpochPermutation(long long epoch) {
  std::lock_guard<std::mutex> lock(perm_mutex_);
  auto it = permutations_.find(epoch);
  if (it != permutations_.end()) return it->second;
  CounterRng rng(DeriveSeed(options_.seed, RngStream::kOrder, static_cast<uint64_t>(epoch)));
  auto perm =
      std::make_shared<const std::vector<int>>(Permutation(static_cast<int>(images_.size()), rng));
  permutations_[epoch] = perm;
  while (permutations_.size() > 4) permutations_.erase(permutations_.begin());
  return perm;
}

PhotometricJitter PhotometricJitter::Draw(float strength, uint64_t seed, long long sample) {
  CounterRng rng(DeriveSeed(seed, RngStream::kPhotometric, static_cast<uint64_t>(sample), 0));
  auto sym = [&](double half) { return static_cast<float>((2 * rng.Uniform() - 1) * half); };
  PhotometricJitter j;
  j.gain = std::exp(sym(0.5 * strength));
  j.gamma = std::exp(sym(0.4 * strength));
  j.bias = sym(0.1 * strength);
  j.sigma = static_cast<float>(rng.Uniform() * 0.02 * strength);
  return j;
}

int BatchScheduler::ImageIndexFor(long long iteration, int slot, int attempt) {
  const long long n = static_cast<long long>(images_.size());
  const long long g = iteration * options_.batch_size + slot;
  auto perm = EpochPermutation(g / n);
  return (*perm)[static_cast<size_t>((g % n + attempt) % n)];
}

void BatchScheduler::BuildSample(long long iteration, int slot, TrainingBatch* batch) {
  const int crop = options_.crop_size;
  const int n_images = static_cast<int>(images_.size());
  cv::Mat bgr;
  int index = -1;
  for (int attempt = 0; attempt < n_images; ++attempt) {
    index = ImageIndexFor(iteration, slot, attempt);
    const std::string& path = images_[index];
    bgr = cv::imread(path, cv::IMREAD_COLOR);
    if (!bgr.empty()) break;
    std::string msg = "cannot decode image '" + path + "' (list entry " + std::to_string(index) +
                      ", batch " + std::to_string(iteration) + ")";
    if (!options_.skip_bad_images) throw IoError(msg);
    std::lock_guard<std::mutex> lock(stats_mutex_);
    bad_images_.insert(path);
  }
  if (bgr.empty()) throw IoError("no image of the list could be decoded");

  SampleOrigin origin;
  origin.image_index = index;
  if (bgr.cols < crop || bgr.rows < crop) {
    if (options_.small_images == SmallImagePolicy::kError) {
      throw IoError("image '" + images_[index] + "' is " + std::to_string(bgr.cols) + " x " +
                    std::to_string(bgr.rows) + ", smaller than the crop size " +
                    std::to_string(crop));
    }
    origin.scale = static_cast<double>(crop) / std::min(bgr.cols, bgr.rows);
    cv::Mat up;
    cv::resize(bgr,
               up,
               cv::Size(std::max(crop, static_cast<int>(std::ceil(bgr.cols * origin.scale))),
                        std::max(crop, static_cast<int>(std::ceil(bgr.rows * origin.scale)))),
               0,
               0,
               cv::INTER_LINEAR);
    bgr = up;
  }
  const long long g = iteration * options_.batch_size + slot;
  CounterRng rng(DeriveSeed(options_.seed, RngStream::kCrop, static_cast<uint64_t>(g)));
  origin.x0 = static_cast<int>(rng.Below(static_cast<uint64_t>(bgr.cols - crop + 1)));
  origin.y0 = static_cast<int>(rng.Below(static_cast<uint64_t>(bgr.rows - crop + 1)));

  const size_t plane = static_cast<size_t>(crop) * crop;
  const int local = slot - batch->first_slot;
  float* r = batch->rgb.data() + static_cast<size_t>(local) * 3 * plane;
  float* gch = r + plane;
  float* b = gch + plane;
  float* grey = batch->grey.data() + static_cast<size_t>(local) * plane;
  constexpr float kInv255 = 1.0f / 255.0f;
  for (int y = 0; y < crop; ++y) {
    const uint8_t* row = bgr.ptr<uint8_t>(origin.y0 + y) + 3 * origin.x0;
    for (int x = 0; x < crop; ++x) {
      const size_t o = static_cast<size_t>(y) * crop + x;
      r[o] = row[3 * x + 2] * kInv255;
      gch[o] = row[3 * x + 1] * kInv255;
      b[o] = row[3 * x] * kInv255;
    }
  }
  if (options_.photometric > 0) {
    const PhotometricJitter j = PhotometricJitter::Draw(options_.photometric, options_.seed, g);
    CounterRng noise(
        DeriveSeed(options_.seed, RngStream::kPhotometric, static_cast<uint64_t>(g), 1));
    for (float* c : {r, gch, b}) {
      for (size_t o = 0; o < plane; ++o) {
        float v = j.gain * std::pow(c[o], j.gamma) + j.bias;
        if (j.sigma > 0) {
          // Box-Muller on two uniforms in (0, 1].
          const double u1 = 1.0 - noise.Uniform(), u2 = noise.Uniform();
          v += j.sigma * static_cast<float>(std::sqrt(-2.0 * std::log(u1)) *
                                            std::cos(6.283185307179586 * u2));
        }
        c[o] = std::min(1.0f, std::max(0.0f, v));
      }
    }
  }
  for (size_t o = 0; o < plane; ++o) grey[o] = 0.299f * r[o] + 0.587f * gch[o] + 0.114f * b[o];
  batch->origins[local] = origin;
}

BatchScheduler::Item BatchScheduler::Build(long long iteration) {
  Item item;
  TrainingBatch& batch = item.batch;
  const int now = ++*alive_;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.max_alive = std::max(stats_.max_alive, now);
  }
  std::shared_ptr<std::atomic<int>> alive = alive_;
  batch.alive_token = std::shared_ptr<void>(new char, [alive](void* p) {
    delete static_cast<char*>(p);
    --*alive;
  });
  batch.iteration = iteration;
  batch.batch_size = options_.SliceCount();
  batch.first_slot = options_.slice_first;
  batch.height = batch.width = options_.crop_size;
  const size_t plane = static_cast<size_t>(options_.crop_size) * options_.crop_size;
  // Everything that allocates stays inside the try: an exception escaping a worker thread
  // would end the process through std::terminate.
  try {
    batch.rgb.resize(plane * 3 * batch.batch_size);
    batch.grey.resize(plane * batch.batch_size);
    batch.origins.resize(batch.batch_size);
    for (int s = 0; s < batch.batch_size; ++s) BuildSample(iteration, batch.first_slot + s, &batch);
  } catch (const std::bad_alloc&) {
    item.error = "out of memory for a batch of " + std::to_string(options_.batch_size) +
                 " crops of " + std::to_string(options_.crop_size) + " x " +
                 std::to_string(options_.crop_size) + " pixels; use a smaller --crop or --batch";
  } catch (const std::exception& e) {
    item.error = e.what();
  }
  return item;
}

void BatchScheduler::WorkerLoop() {
  while (!stopped_) {
    const long long it = next_claim_.fetch_add(1);
    if (options_.end_iteration >= 0 && it >= options_.end_iteration) return;
    const auto t0 = Clock::now();
    Item item = Build(it);
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      stats_.build_seconds += Seconds(t0, Clock::now());
    }
    {
      std::unique_lock<std::mutex> lock(order_mutex_);
      order_cv_.wait(lock, [&] { return stopped_ || next_push_ == it; });
      if (stopped_) return;
    }
    // Only the worker holding batch next_push_ gets here, so pushes happen in order; the lock is
    // not held across the (possibly blocking) Push so that Stop() can always take it.
    const bool pushed = queue_.Push(std::move(item));
    {
      std::lock_guard<std::mutex> lock(order_mutex_);
      ++next_push_;
    }
    order_cv_.notify_all();
    if (!pushed) return;
  }
}

TrainingBatch BatchScheduler::Next() {
  if (stopped_) throw InvalidArgument("BatchScheduler::Next after Stop()");
  if (options_.end_iteration >= 0 && next_pop_ >= options_.end_iteration) {
    throw InvalidArgument("BatchScheduler::Next past end_iteration " +
                          std::to_string(options_.end_iteration));
  }
  const auto t0 = Clock::now();
  Job<Item> job = queue_.Pop();
  const double waited = Seconds(t0, Clock::now());
  if (!job.IsValid()) throw InvalidArgument("BatchScheduler stopped while waiting for a batch");
  ++next_pop_;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.batches++;
    stats_.wait_seconds += waited;
    stats_.last_wait_seconds = waited;
  }
  Item& item = job.Data();
  if (!item.error.empty()) throw IoError(item.error);
  return std::move(item.batch);
}

SchedulerStats BatchScheduler::stats() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return stats_;
}

std::vector<std::string> BatchScheduler::bad_images() const {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  return {bad_images_.begin(), bad_images_.end()};
}

}  // namespace ness::training
