// SPDX-License-Identifier: MIT
// The extraction pipeline: N decoder threads fill slots indexed by input position, at most
// queue_size ahead of the detectors (extraction/decode_queue); one thread per worker (device)
// detects and describes the next job (extraction/detect_workers); the calling thread takes
// result after result in input order and writes. Output order and content therefore depend
// neither on the threads nor on which worker ran an image.
#include "ness/extraction.hpp"

#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <functional>
#include <set>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "base/util/check_options.hpp"
#include "libness/src/extraction/decode_queue.hpp"
#include "libness/src/extraction/detect_workers.hpp"

namespace ness {

namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The workers of a run: callbacks.workers, or one made of callbacks.detect and describe.
std::vector<ExtractionWorker> WorkersOf(const ExtractionCallbacks& callbacks) {
  if (!callbacks.workers.empty()) {
    if (callbacks.detect || callbacks.describe) {
      throw InvalidArgument(
          "RunExtraction: give callbacks.detect / describe or callbacks.workers, not both");
    }
    if (callbacks.workers.size() > static_cast<size_t>(kMaxExtractionWorkers)) {
      throw InvalidArgument("RunExtraction: " + std::to_string(callbacks.workers.size()) +
                            " workers, more than " + std::to_string(kMaxExtractionWorkers));
    }
    for (const auto& w : callbacks.workers) {
      if (!w.detect) {
        throw InvalidArgument("RunExtraction: worker '" + w.name + "' has no detect function");
      }
    }
    return callbacks.workers;
  }
  if (!callbacks.detect) throw InvalidArgument("RunExtraction: callbacks.detect is required");
  ExtractionWorker one;
  one.detect = callbacks.detect;
  one.describe = callbacks.describe;
  return {one};
}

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
  const std::vector<ExtractionWorker> workers = WorkersOf(callbacks);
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
  internal::DecodeQueue queue(jobs, options.threads, options.queue_size, options.load);
  const bool keep_maps = !options.save_maps_dir.empty();
  // One worker stays in step with the writer (nothing is detected that a stop would drop);
  // several run up to queue_size images ahead of it besides one each, so that a slower device
  // holds the others back only that far (docs/extraction.md section Several devices).
  const size_t ahead =
      workers.size() == 1 ? 0 : workers.size() - 1 + static_cast<size_t>(options.queue_size);
  internal::DetectWorkers detectors(jobs, queue, workers, keep_maps, ahead, callbacks.cancel);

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
    internal::Detected detected = detectors.Take(static_cast<size_t>(job_of[i]));
    summary.times.decode += detected.decode_seconds;
    if (detected.exception) std::rethrow_exception(detected.exception);
    if (!detected.error.empty()) {
      fail(detected.error);
      report();
      continue;
    }
    try {
      const ImageFeatures& features = detected.features;
      const auto t0 = std::chrono::steady_clock::now();
      if (keep_maps) {
        if (detected.score_map.empty()) {
          throw InvalidArgument("the detector returned no score map for --save-maps");
        }
        WriteNpyMap(ScoreMapPath(options, entry.name), detected.score_map);
        if (!detected.ness_map.empty()) {
          WriteNpyMap(NessMapPath(options, entry.name), detected.ness_map);
        }
      }
      if (!options.draw_dir.empty()) {
        WritePng(DrawingPath(options, entry.name),
                 DrawKeypoints(detected.image, features.keypoints));
      }
      writer.Write(features);
      summary.times.write += SecondsSince(t0);
      ++summary.written;
      ++since_checkpoint;
      summary.keypoints += static_cast<long long>(features.keypoints.size());
    } catch (const IoError& e) {
      // Writing failed (detection errors came as detected.error): a full disk, a read-only
      // or vanished folder. Every further image would fail the same way, so stop (the caller
      // commits what was written and reports it).
      fail(entry.path + ": " + e.what());
      summary.output_error = e.what();
      report();
      break;
    } catch (const Error& e) {
      fail(entry.path + ": " + e.what());
    } catch (const cv::Exception& e) {
      fail(entry.path + ": OpenCV error: " + e.what());
    }
    report();
    const auto t0 = std::chrono::steady_clock::now();
    maybe_checkpoint();  // a failing checkpoint (disk full) throws: the run cannot go on safely
    summary.times.write += SecondsSince(t0);
  }
  detectors.Stop();
  summary.workers = detectors.summaries();
  for (const auto& w : summary.workers) {
    summary.times.wait += w.wait;
    summary.times.detect += w.detect;
    summary.times.describe += w.describe;
  }
  summary.seconds = elapsed();
  return summary;
}

}  // namespace ness
