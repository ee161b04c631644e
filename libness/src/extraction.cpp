// SPDX-License-Identifier: MIT
// The extraction pipeline: N decoder threads fill slots indexed by input position, at most
// queue_size ahead of the consumer; the calling thread takes slot after slot in input order,
// detects, describes and writes. Output order and content therefore do not depend on threads.
#include "ness/extraction.hpp"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <system_error>
#include <thread>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "base/util/check_options.hpp"

namespace ness {

namespace {

struct Decoded {
  cv::Mat image;
  std::string error;   // "<path>: reason" when decoding failed
  double seconds = 0;  // spent reading and decoding it
};

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

class DecodeQueue {
 public:
  DecodeQueue(const std::vector<const ImageEntry*>& jobs,
              int threads,
              int capacity,
              const ImageLoadOptions& load)
      : jobs_(jobs), capacity_(capacity), load_(load) {
    try {
      for (int t = 0; t < threads; ++t) workers_.emplace_back([this] { Work(); });
    } catch (const std::system_error& e) {
      // The system refused a thread (memory or process limits): stop the ones started, then
      // report it (a joinable std::thread destroyed during unwinding would call terminate).
      const size_t started = workers_.size();
      Stop();
      throw Error("cannot start " + std::to_string(threads) + " image decoding threads (" +
                  std::to_string(started) + " started): " + e.what() +
                  "; use fewer --threads or raise the memory / process limits");
    }
  }

  ~DecodeQueue() { Stop(); }

  void Stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    for (auto& w : workers_) w.join();
    workers_.clear();
  }

  // The decoded job `index` (blocks until ready). Call with index 0, 1, 2, ...
  Decoded Take(size_t index) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return ready_.count(index) > 0; });
    Decoded d = std::move(ready_[index]);
    ready_.erase(index);
    consumed_ = index + 1;
    cv_.notify_all();
    return d;
  }

 private:
  void Work() {
    for (;;) {
      size_t index;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock,
                 [&] { return stop_ || next_ >= jobs_.size() || next_ < consumed_ + capacity_; });
        if (stop_ || next_ >= jobs_.size()) return;
        index = next_++;
      }
      Decoded d;
      const auto t0 = std::chrono::steady_clock::now();
      try {
        d.image = LoadImage(jobs_[index]->path, load_);
      } catch (const Error& e) {
        d.error = e.what();
      } catch (const std::exception& e) {
        d.error = jobs_[index]->path + ": " + e.what();
      }
      d.seconds = SecondsSince(t0);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        ready_[index] = std::move(d);
      }
      cv_.notify_all();
    }
  }

  const std::vector<const ImageEntry*>& jobs_;
  const size_t capacity_;
  const ImageLoadOptions load_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<size_t, Decoded> ready_;
  size_t next_ = 0;
  size_t consumed_ = 0;
  bool stop_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace

bool ExtractionOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& what, int value, const std::string& constraint) {
    if (error) {
      *error = "Invalid ExtractionOptions::" + what + " = " + std::to_string(value) +
               ". Violated constraint: " + constraint;
    }
    return false;
  };
  if (threads < 1 || threads > kMaxExtractionThreads)
    return fail("threads", threads, "threads in [1, 256]");
  if (queue_size < 1 || queue_size > kMaxExtractionQueue)
    return fail("queue_size", queue_size, "queue_size in [1, 1024]");
  if (checkpoint_images < 0) {
    return fail("checkpoint_images", checkpoint_images, "checkpoint_images >= 0");
  }
  if (!(checkpoint_seconds >= 0)) {
    if (error) {
      *error =
          "Invalid ExtractionOptions::checkpoint_seconds = " + std::to_string(checkpoint_seconds) +
          ". Violated constraint: >= 0";
    }
    return false;
  }
  std::string load_error;
  if (!load.Check(&load_error)) {
    if (error) *error = "Invalid ExtractionOptions::load: " + load_error;
    return false;
  }
  return true;
}

ExtractionSummary RunExtraction(const std::vector<ImageEntry>& images,
                                FeatureWriter& writer,
                                const ExtractionOptions& options,
                                const ExtractionCallbacks& callbacks) {
  util::ThrowIfInvalid(options);
  if (!callbacks.detect) throw InvalidArgument("RunExtraction: callbacks.detect is required");
  CheckExtractionOutputs(images, writer, options);
  const auto start = std::chrono::steady_clock::now();
  ExtractionSummary summary;
  summary.total = static_cast<int>(images.size());
  ExtractionProgress progress;
  progress.total = summary.total;

  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  auto report = [&] {
    progress.done = summary.written + summary.skipped + summary.failed;
    progress.failed = summary.failed;
    progress.seconds = elapsed();
    if (callbacks.progress) callbacks.progress(progress);
  };
  auto fail = [&](const std::string& message) {
    ++summary.failed;
    summary.errors.push_back(message);
    if (callbacks.on_error) callbacks.on_error(message);
  };

  // Entries that fail before decoding or are already done never reach the decoders.
  std::vector<const ImageEntry*> jobs;
  std::vector<int> job_of(images.size(), -1);
  for (size_t i = 0; i < images.size(); ++i) {
    const ImageEntry& e = images[i];
    if (e.error.empty() && !(options.resume && writer.Contains(e.name))) {
      job_of[i] = static_cast<int>(jobs.size());
      jobs.push_back(&e);
    }
  }
  // Shared folders: only the files of this run's images, relative to their folder.
  std::function<bool(const std::string&)> owned;
  std::set<std::string> own_files;
  if (options.shared_output_folders) {
    for (const auto& e : images) {
      if (e.name.empty()) continue;
      own_files.insert(e.name + ".npy");
      own_files.insert(e.name + ".ness.npy");
      own_files.insert(std::filesystem::path(e.name).replace_extension(".png").generic_string());
    }
    owned = [&own_files](const std::string& relative) { return own_files.count(relative) > 0; };
  }
  for (const std::string& dir : {options.save_maps_dir, options.draw_dir}) {
    if (dir.empty()) continue;
    for (auto& f : io::RemoveStaleTempFiles(dir, true, "", owned)) {
      summary.stale_files_removed.push_back(std::move(f));
    }
  }
  DecodeQueue queue(jobs, options.threads, options.queue_size, options.load);
  const bool keep_maps = !options.save_maps_dir.empty();

  // Checkpoints: by count or time, never closer than 20 x the last one's duration.
  auto last_checkpoint = std::chrono::steady_clock::now();
  double last_checkpoint_seconds = 0;
  int since_checkpoint = 0;
  auto maybe_checkpoint = [&] {
    if (since_checkpoint == 0) return;
    const auto now = std::chrono::steady_clock::now();
    const double since = std::chrono::duration<double>(now - last_checkpoint).count();
    const bool due =
        (options.checkpoint_images > 0 && since_checkpoint >= options.checkpoint_images) ||
        (options.checkpoint_seconds > 0 && since >= options.checkpoint_seconds);
    if (!due || since < 20 * last_checkpoint_seconds) return;
    writer.Checkpoint();
    last_checkpoint = std::chrono::steady_clock::now();
    last_checkpoint_seconds = std::chrono::duration<double>(last_checkpoint - now).count();
    since_checkpoint = 0;
    ++summary.checkpoints;
  };

  for (size_t i = 0; i < images.size(); ++i) {
    if (callbacks.cancel && callbacks.cancel->load()) {
      summary.cancelled = true;
      break;
    }
    const ImageEntry& entry = images[i];
    if (!entry.error.empty()) {
      fail(entry.path + ": " + entry.error);
      report();
      continue;
    }
    if (job_of[i] < 0) {
      ++summary.skipped;
      report();
      continue;
    }
    auto t0 = std::chrono::steady_clock::now();
    Decoded decoded = queue.Take(static_cast<size_t>(job_of[i]));
    summary.times.wait += SecondsSince(t0);
    summary.times.decode += decoded.seconds;
    if (!decoded.error.empty()) {
      fail(decoded.error);
      report();
      continue;
    }
    bool writing = false;  // an IoError while writing means the outputs cannot take more
    try {
      t0 = std::chrono::steady_clock::now();
      Detection detection = callbacks.detect(decoded.image, keep_maps);
      summary.times.detect += SecondsSince(t0);
      ImageFeatures features;
      features.name = entry.name;
      features.width = decoded.image.cols;
      features.height = decoded.image.rows;
      features.keypoints = std::move(detection.keypoints);
      for (const auto& k : features.keypoints) {
        if (!std::isnan(k.stability)) features.has_stability = true;
      }
      t0 = std::chrono::steady_clock::now();
      if (callbacks.describe) callbacks.describe(decoded.image, &features);
      summary.times.describe += SecondsSince(t0);
      writing = true;
      t0 = std::chrono::steady_clock::now();
      if (keep_maps) {
        if (detection.score_map.empty()) {
          throw InvalidArgument("the detector returned no score map for --save-maps");
        }
        WriteNpyMap(ScoreMapPath(options, entry.name), detection.score_map);
        if (!detection.ness_map.empty()) {
          WriteNpyMap(NessMapPath(options, entry.name), detection.ness_map);
        }
      }
      if (!options.draw_dir.empty()) {
        WritePng(DrawingPath(options, entry.name),
                 DrawKeypoints(decoded.image, features.keypoints));
      }
      writer.Write(features);
      summary.times.write += SecondsSince(t0);
      ++summary.written;
      ++since_checkpoint;
      summary.keypoints += static_cast<long long>(features.keypoints.size());
    } catch (const IoError& e) {
      fail(entry.path + ": " + e.what());
      if (writing) {
        // A full disk, a read-only or vanished folder: every further image would fail the
        // same way, so stop (the caller commits what was written and reports it).
        summary.output_error = e.what();
        report();
        break;
      }
    } catch (const Error& e) {
      fail(entry.path + ": " + e.what());
    } catch (const cv::Exception& e) {
      fail(entry.path + ": OpenCV error: " + e.what());
    }
    report();
    t0 = std::chrono::steady_clock::now();
    maybe_checkpoint();  // a failing checkpoint (disk full) throws: the run cannot go on safely
    summary.times.write += SecondsSince(t0);
  }
  summary.seconds = elapsed();
  return summary;
}

}  // namespace ness
