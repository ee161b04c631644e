// SPDX-License-Identifier: MIT
// The host batch scheduler of `ness train`: worker threads decode, crop and convert
// the next training batches while the device computes, through a bounded JobQueue.
//
// THREADING CONTRACT
// - Workers (num_workers std::threads) touch host memory only: OpenCV decoding, cropping and
//   colour conversion. They never call OpenCL; the device queue belongs to the consumer.
// - One consumer thread (the training loop) calls Next(); it then uploads the batch on its own
//   in-order queue (enqueueWriteBuffer before the step's kernels, which orders H2D -> kernels
//   -> D2H of the loss). Next() and Stop() must not be called concurrently from two threads.
// - Worker w claims iteration i from an atomic counter, builds batch i, then waits for its turn
//   (batches are pushed strictly in iteration order) and pushes into a queue of queue_capacity.
//   So at most queue_capacity + num_workers batches exist inside the scheduler at once, plus the
//   ones the consumer still holds (stats().max_alive counts every live batch, wherever it is).
// - Stop() (also run by the destructor) stops the queue, wakes every waiting worker and joins
//   them; no wait in the scheduler can outlive Stop().
//
// DETERMINISM: the content of batch i depends only on (seed, i, the list, the options): sample
// g = i * batch_size + slot is image perm_e[g % N] with e = g / N and perm_e a permutation drawn
// from (seed, e); its crop position comes from (seed, g). Thread count and timing do not matter.
//
// IMAGES SMALLER THAN THE CROP (documented choice, SmallImagePolicy::kUpscale, the default):
// the image is enlarged (bilinear) so that its shorter side equals the crop size, then cropped.
// Padding was rejected: zero or mirrored borders create artificial corners that the stability
// target would then train on. kError stops with an IoError naming the file instead.
// BAD IMAGES (unreadable / not an image): by default Next() throws IoError naming the file and
// the batch. With skip_bad_images the sample moves on to the next image of the same epoch's
// permutation (deterministic), and bad_images() lists what was skipped.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "libness/src/training/job_queue.hpp"

namespace ness::training {

enum class SmallImagePolicy { kUpscale, kError };

struct BatchSchedulerOptions {
  int crop_size = 560;            // square crops, pixels (paper: 560)
  int batch_size = 7;             // images per batch (paper: 7)
  int num_workers = 2;            // decoding threads (>= 1)
  int queue_capacity = 2;         // finished batches waiting for the consumer (>= 1)
  uint64_t seed = 0;              // order and crops
  long long first_iteration = 0;  // the first batch Next() returns (resume)
  long long end_iteration = -1;   // exclusive; workers prefetch nothing beyond it (-1: unbounded)
  SmallImagePolicy small_images = SmallImagePolicy::kUpscale;
  bool skip_bad_images = false;
  // Photometric augmentation strength in [0, 1] (0: off): per crop a gain, bias and gamma and
  // per pixel Gaussian noise, drawn from (seed, sample); see PhotometricJitter.
  float photometric = 0.0f;
  // Data-parallel training (docs/training.md): this process builds only samples [slice_first,
  // slice_first + slice_count) of every batch (slice_count -1: all of them). A sample is the
  // same whatever slice it falls in (it depends on its slot in the whole batch).
  int slice_first = 0;
  int slice_count = -1;

  bool Check(std::string* error) const;
  int SliceCount() const { return slice_count < 0 ? batch_size : slice_count; }
};

// The photometric change of one sample at strength s in [0, 1]: v' = clamp(gain * v^gamma +
// bias + noise, 0, 1) on each RGB channel in [0, 1], with ln gain ~ U(-0.5 s, 0.5 s),
// ln gamma ~ U(-0.4 s, 0.4 s), bias ~ U(-0.1 s, 0.1 s) and noise ~ N(0, sigma^2) per pixel and
// channel, sigma ~ U(0, 0.02 s). A pure function of (seed, global sample index).
struct PhotometricJitter {
  float gain = 1, gamma = 1, bias = 0, sigma = 0;
  static PhotometricJitter Draw(float strength, uint64_t seed, long long sample);
};

// Where one sample of a batch came from.
struct SampleOrigin {
  int image_index = -1;  // into the list
  int x0 = 0, y0 = 0;    // crop corner in the (possibly upscaled) image, pixels
  double scale = 1.0;    // upscale factor applied before cropping (1 = none)
};

struct TrainingBatch {
  long long iteration = -1;
  int batch_size = 0;         // samples in this batch (this process's slice of it)
  int first_slot = 0;         // the slot of sample 0 in the whole batch
  int height = 0, width = 0;  // == crop_size
  // RGB in [0, 1], planar: rgb[((n * 3 + c) * height + y) * width + x], c = 0 R, 1 G, 2 B.
  std::vector<float> rgb;
  // Grey = 0.299 R + 0.587 G + 0.114 B (docs/algorithm.md section 1): grey[(n * height + y) * width
  // + x].
  std::vector<float> grey;
  std::vector<SampleOrigin> origins;  // batch_size entries
  std::shared_ptr<void> alive_token;  // counts this batch in SchedulerStats::max_alive
};

struct SchedulerStats {
  long long batches = 0;    // returned by Next()
  double wait_seconds = 0;  // total time Next() blocked waiting for a batch
  double last_wait_seconds = 0;
  double build_seconds = 0;  // total worker time decoding + cropping + converting
  int max_alive = 0;         // most batches alive at once (building, queued, or held by the
                             // consumer): the memory bound, batch bytes times this
};

class BatchScheduler {
 public:
  // images: paths (LoadImageList). Throws InvalidArgument on bad options or an empty list.
  // Starts the workers immediately.
  BatchScheduler(std::vector<std::string> images, const BatchSchedulerOptions& options);
  ~BatchScheduler();
  BatchScheduler(const BatchScheduler&) = delete;
  BatchScheduler& operator=(const BatchScheduler&) = delete;

  // The next batch in iteration order (blocks). Throws IoError for a bad image (see above), and
  // InvalidArgument after Stop() or past end_iteration.
  TrainingBatch Next();
  // Stops and joins the workers. Idempotent; safe while workers are blocked.
  void Stop();

  SchedulerStats stats() const;
  std::vector<std::string> bad_images() const;
  const std::vector<std::string>& images() const { return images_; }

  // The image index and crop RNG seed of sample `slot` of batch `iteration` (no decoding):
  // what the workers use, exposed for tests and logs.
  int ImageIndexFor(long long iteration, int slot, int attempt = 0);

 private:
  struct Item {
    TrainingBatch batch;
    std::string error;  // non-empty: Next() throws IoError(error)
  };
  void WorkerLoop();
  Item Build(long long iteration);
  // Builds the sample of `slot` (in the whole batch) into position slot - batch->first_slot.
  void BuildSample(long long iteration, int slot, TrainingBatch* batch);
  std::shared_ptr<const std::vector<int>> EpochPermutation(long long epoch);

  std::vector<std::string> images_;
  BatchSchedulerOptions options_;
  JobQueue<Item> queue_;
  std::vector<std::thread> workers_;
  std::atomic<long long> next_claim_;
  std::atomic<bool> stopped_{false};
  std::shared_ptr<std::atomic<int>> alive_ = std::make_shared<std::atomic<int>>(0);

  std::mutex order_mutex_;  // guards next_push_
  std::condition_variable order_cv_;
  long long next_push_;

  long long next_pop_;  // consumer only
  mutable std::mutex stats_mutex_;
  SchedulerStats stats_;
  std::set<std::string> bad_images_;

  std::mutex perm_mutex_;
  std::map<long long, std::shared_ptr<const std::vector<int>>> permutations_;  // recent epochs
};

}  // namespace ness::training
