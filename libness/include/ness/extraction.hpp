// SPDX-License-Identifier: MIT
// Batch feature extraction over an image collection: decoding on worker threads (bounded
// queue) overlapping detection on one thread per device (ExtractionWorker), results written in
// input order through a FeatureWriter on the calling thread, one bad image never stopping the
// others. The detector and descriptor are passed as functions so that any Detector (or a test
// double) can drive it.
#pragma once

#include <atomic>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ness/detector.hpp"
#include "ness/feature_io.hpp"
#include "ness/image_input.hpp"

namespace ness {

// Bounds of ExtractionOptions::threads and queue_size: each decoding thread holds a stack and
// a decoded image, each queue slot a decoded image.
constexpr int kMaxExtractionThreads = 256;
constexpr int kMaxExtractionQueue = 1024;

struct ExtractionOptions {
  // Decoding threads, in [1, kMaxExtractionThreads]. Each detector runs on a thread of its own
  // (ExtractionWorker). When the system cannot start them all, RunExtraction throws ness::Error.
  int threads = 2;
  // Decoded images waiting for the detectors, at most, in [1, kMaxExtractionQueue]: bounds
  // memory. With several workers also how far they may run ahead of the writer (images
  // detected and not yet written, besides one per worker; docs/extraction.md section Several
  // devices).
  int queue_size = 4;
  // Skip images the writer already Contains().
  bool resume = false;
  // Per image, when non-empty: the dense score map as "<save_maps_dir>/<name>.npy" (float32
  // H x W; ness-st also writes its NeSS map as "<name>.ness.npy"), and a drawing as
  // "<draw_dir>/<name with its extension replaced by .png>".
  std::string save_maps_dir;
  std::string draw_dir;
  // How the decoder threads read images (size and pixel limits, corrupt JPEG data).
  ImageLoadOptions load;
  // Files besides the images that no output may replace (list files, the model).
  std::vector<std::string> protected_files;
  // Durable progress: writer.Checkpoint() after `checkpoint_images` written images or
  // `checkpoint_seconds` seconds, whichever comes first (0 turns a trigger off), so that a run
  // killed hard keeps every image finished before the last checkpoint. A checkpoint copies the
  // whole hdf5 output, so the next one waits at least 20 times as long as the last one took:
  // checkpoints cost at most about 5 % of the run however large the output grows.
  int checkpoint_images = 500;
  double checkpoint_seconds = 120;
  // The run is one shard of a collection (ness/shard.hpp) whose other shards may write into the
  // same save_maps_dir / draw_dir, from other machines: of the temporary files left there by
  // ended runs, only those of this run's images are removed (another machine's PIDs mean
  // nothing here). Otherwise every one whose process is gone.
  bool shared_output_folders = false;

  bool Check(std::string* error) const;
};

struct ExtractionProgress {
  int done = 0;   // images finished (written, skipped or failed)
  int total = 0;  // images in the run
  int failed = 0;
  double seconds = 0;  // since the start
};

// The most detecting workers of one run (ExtractionCallbacks::workers).
constexpr int kMaxExtractionWorkers = 64;

// One detecting worker: a detector (and its device queue) driven by a thread of its own. Each
// takes the next image in input order; the writer still writes in input order, so the outputs
// do not depend on which worker ran an image as long as the workers compute the same features.
struct ExtractionWorker {
  // Its name in ExtractionSummary::workers ("#0 pthread-haswell").
  std::string name;
  // Required. Detects on a decoded image; keep_maps asks for Detection::score_map.
  std::function<Detection(const cv::Mat& image, bool keep_maps)> detect;
  // Optional: fills features->descriptors / descriptor_kind / keypoint_scale. May drop or
  // reorder keypoints (then it updates features->keypoints to match the descriptor rows).
  std::function<void(const cv::Mat& image, ImageFeatures* features)> describe;
};

struct ExtractionCallbacks {
  // One worker: detect (required unless `workers` is given) and describe (optional), as in
  // ExtractionWorker. They run on a thread of their own, one image at a time, never ahead of
  // the writer: an image is detected only once the writer has written the ones before it.
  std::function<Detection(const cv::Mat& image, bool keep_maps)> detect;
  std::function<void(const cv::Mat& image, ImageFeatures* features)> describe;
  // Several workers (one per device), at most kMaxExtractionWorkers, instead of detect and
  // describe (give one or the other). Each calls only its own functions, from its own thread;
  // together they run up to ExtractionOptions::queue_size images ahead of the writer.
  std::vector<ExtractionWorker> workers;
  // Optional: called after every image on the calling thread.
  std::function<void(const ExtractionProgress&)> progress;
  // Optional: one message per failed image ("<path>: <reason>").
  std::function<void(const std::string& message)> on_error;
  // Optional: when it becomes true, no new image is started; the run returns early.
  const std::atomic<bool>* cancel = nullptr;
};

// Where a run's time went, in seconds. decode is summed over the decoder threads (it overlaps
// the rest); wait, detect and describe are summed over the workers: wait is their time blocked
// on a decoded image (0 when decoding keeps ahead of the devices), detect and describe their
// work per image; write (score maps, drawings, the writer and its checkpoints) is the calling
// thread's work per image. With one worker detect + describe + write + wait <= the run's time.
struct ExtractionTimes {
  double decode = 0;
  double wait = 0;
  double detect = 0;
  double describe = 0;
  double write = 0;
};

// One worker's share of a run.
struct ExtractionWorkerSummary {
  std::string name;  // ExtractionWorker::name
  int images = 0;    // images it detected (written or not)
  int failed = 0;    // of those, the ones its detect or describe failed on
  double detect = 0;
  double describe = 0;
  double wait = 0;
};

struct ExtractionSummary {
  int total = 0;    // entries given
  int written = 0;  // features written
  int skipped = 0;  // already in the output (resume)
  int failed = 0;   // errors (decoding, detection, writing)
  bool cancelled = false;
  // Non-empty when writing an image's outputs failed with IoError (disk full, read-only file
  // system): the run stopped there; the message names the file and the reason.
  std::string output_error;
  double seconds = 0;
  long long keypoints = 0;  // over the written images
  int checkpoints = 0;      // writer.Checkpoint() calls
  ExtractionTimes times;
  std::vector<ExtractionWorkerSummary> workers;  // one per worker, in the order given
  std::vector<std::string> errors;
  // Temporary files of ended runs removed from the score-map and drawing folders.
  std::vector<std::string> stale_files_removed;
};

// Checks the files a run would write before any work (RunExtraction calls it first; call it
// earlier to fail before loading a detector). For every image to be processed (no `error`, not
// skipped by resume): its name is usable (relative, no '..'), and its score maps, drawing and
// the writer's PlannedFiles lie inside their folders (symbolic links resolved), replace no
// input (an image, options.protected_files; compared by device and inode), are not existing
// directories, and neither coincide nor need a folder where another is a file (the drawings
// of x.png and x.jpg are both x.png); the writer's NameConflicts are refused too. Throws
// InvalidArgument listing the problems (the first 10 and a count).
void CheckExtractionOutputs(const std::vector<ImageEntry>& images,
                            const FeatureWriter& writer,
                            const ExtractionOptions& options);

// Where RunExtraction writes the score map, the NeSS map (ness-st) and the drawing of `name`:
// "<save_maps_dir>/<name>.npy", "<save_maps_dir>/<name>.ness.npy",
// "<draw_dir>/<name with its extension replaced by .png>".
std::string ScoreMapPath(const ExtractionOptions& options, const std::string& name);
std::string NessMapPath(const ExtractionOptions& options, const std::string& name);
std::string DrawingPath(const ExtractionOptions& options, const std::string& name);

// Runs the pipeline. Per-image errors (ness::Error, cv::Exception) are counted and reported;
// an IoError while writing an image's outputs also stops the run (output_error). Errors of
// the options, of CheckExtractionOutputs and of writer.Checkpoint() throw (the output then
// keeps its last checkpoint), as does any other exception of a worker, when the writer reaches
// its image. Images detected ahead of a stop (cancel, output error) are not written. Does not
// call writer.Commit().
ExtractionSummary RunExtraction(const std::vector<ImageEntry>& images,
                                FeatureWriter& writer,
                                const ExtractionOptions& options,
                                const ExtractionCallbacks& callbacks);

}  // namespace ness
