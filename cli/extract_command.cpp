// SPDX-License-Identifier: MIT
// `ness extract`: keypoints (and descriptors) for image files, directories and list files,
// written as hloc HDF5, COLMAP text, a COLMAP database or npz; optional score maps and drawings;
// resumable. Ctrl-C stops after the current image and commits what is done (rerun with --resume).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "ness/descriptor.hpp"
#include "ness/detector.hpp"
#include "ness/device.hpp"
#include "ness/error.hpp"
#include "ness/extraction.hpp"
#include "ness/feature_io.hpp"
#include "ness/image_input.hpp"
#include "ness/ness_model.hpp"
#include "ness/shard.hpp"
#include "ness/stability.hpp"
#include "ness/version.hpp"

#include "base/util/check_options.hpp"
#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "cli/stop_signals.hpp"

namespace ness::cli {

namespace {

struct ExtractArgs {
  std::string detector = "shi-tomasi";
  int num_keypoints = 2048;
  std::string descriptor;  // "" = sift for colmap, none otherwise
  float descriptor_size = DescriptorOptions{}.keypoint_size;
  std::string format = "hdf5";
  std::string output;
  std::string root;
  std::string save_maps;
  std::string model;
  std::string draw;
  bool with_stability = false;
  bool resume = false;
  bool accept_corrupt = false;
  bool as_half = false;
  int checkpoint_every = ExtractionOptions{}.checkpoint_images;
  double checkpoint_seconds = ExtractionOptions{}.checkpoint_seconds;
  int threads = 2;
  int queue = 0;
  int nms_size = 5;
  int border = 2;
  ScoreThresholdArg score_threshold;
  bool no_subpixel = false;
  std::string subpixel_method = "newton";
  long long max_pixels = 0;
  std::string progress = "auto";
  std::string shard;          // "K/N"; empty: every image
  std::string camera_model;   // "" = ColmapCameraOptions' default
  std::string camera_params;  // "f,cx,cy,..."; "" = from each image's size
  bool single_camera = false;
  std::vector<std::string> inputs;
  DeviceOptions device;
};

// The device's pixel limit for one image, by detector: the memory model of
// docs/reliability.md (section Memory of NeSS-ST), checked against the size an image's header
// declares, before its pixels are decoded.
struct PixelLimit {
  long long pixels = 0;
  std::string reason;  // "pthread-haswell, 22057 MiB at 40 bytes per pixel"
};

// The classical detectors: about 40 bytes of device memory per pixel (input up to 16 B, grey,
// score and NMS maps), 32-bit indices.
constexpr long long kDeviceBytesPerPixel = 40;
// NeSS-ST adds the U-Net. Its map is computed in tiles of at most 1280 x 1280 pixels (1024 map
// pixels and a 128-pixel halo; NessModel::ComputeMap), so the activations of one tile, about
// 1.45 KB per tile pixel (2.4 GB), come on top of buffers of the image's size (the float RGB
// image and the map on the host, the classical maps): measured with /usr/bin/time -v, the table
// of docs/reliability.md (section Memory of NeSS-ST).
constexpr long long kNessStTileBytes = 1450LL * 1280 * 1280;
constexpr long long kNessStBytesPerPixel = 150;
// The widest tensors of a tile (80 channels x 4 bytes, halo included) must fit in one buffer.
constexpr long long kNessStWidestTileBytes = 80LL * 4 * 1282 * 1298;

PixelLimit MaxImagePixels(const DeviceInfo& device, DetectorKind kind) {
  const long long int_limit = (1LL << 31) - 1;
  const long long mib = device.global_memory_bytes >> 20;
  PixelLimit limit;
  if (kind != DetectorKind::kNessSt) {
    const long long by_memory = device.global_memory_bytes / kDeviceBytesPerPixel;
    limit.pixels = std::min<long long>(by_memory > 0 ? by_memory : int_limit, int_limit);
    limit.reason = device.name + ", " + std::to_string(mib) + " MiB at " +
                   std::to_string(kDeviceBytesPerPixel) + " bytes per pixel, 32-bit indices";
    return limit;
  }
  limit.pixels = int_limit;
  limit.reason = "NeSS-ST on " + device.name + ": 32-bit indices";
  if (device.max_alloc_bytes > 0 && device.max_alloc_bytes < kNessStWidestTileBytes) {
    // The device cannot hold a whole tile: only images of one smaller tile fit, at
    // 80 x 4 bytes per pixel in its widest buffer.
    limit.pixels = device.max_alloc_bytes / (80 * 4 + 8);
    limit.reason = "NeSS-ST on " + device.name + ": its largest buffer of " +
                   std::to_string(device.max_alloc_bytes >> 20) + " MiB holds the U-Net's " +
                   "80-channel tensors of " + std::to_string(limit.pixels) + " pixels";
    return limit;
  }
  const long long room = device.global_memory_bytes - kNessStTileBytes;
  if (device.global_memory_bytes > 0 && room <= 0) {
    // Less memory than a whole tile: images of one smaller tile, untiled.
    limit.pixels = device.global_memory_bytes / 1450;
    limit.reason = "NeSS-ST on " + device.name + ", " + std::to_string(mib) + " MiB at 1450 " +
                   "bytes per pixel (less than a whole U-Net tile)";
  } else if (device.global_memory_bytes > 0 && room / kNessStBytesPerPixel < limit.pixels) {
    limit.pixels = room / kNessStBytesPerPixel;
    limit.reason = "NeSS-ST on " + device.name + ", " + std::to_string(mib) +
                   " MiB: " + std::to_string(kNessStTileBytes >> 20) +
                   " MiB for a U-Net tile and " + std::to_string(kNessStBytesPerPixel) +
                   " bytes per pixel";
  }
  return limit;
}

// The shortest decimal that reads back as `v` ("0.003", not std::to_string's "0.003000", which
// would make 1e-7 and 2e-7 the same setting).
std::string Decimal(float v) {
  char buf[32];
  for (int digits = 6; digits <= 9; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, static_cast<double>(v));
    if (std::strtof(buf, nullptr) == v) break;
  }
  return buf;
}

std::string DefaultOutput(FeatureFormat format) {
  switch (format) {
    case FeatureFormat::kHdf5:
      return "features.h5";
    case FeatureFormat::kColmap:
      return "features_colmap";
    case FeatureFormat::kNpz:
      return "features_npz";
    case FeatureFormat::kColmapDb:
      return "database.db";
  }
  return "features";
}

// --camera-params: comma-separated finite numbers.
std::vector<double> ParseCameraParams(const std::string& text) {
  std::vector<double> params;
  size_t begin = 0;
  while (begin <= text.size()) {
    const size_t comma = std::min(text.find(',', begin), text.size());
    const std::string field = text.substr(begin, comma - begin);
    char* end = nullptr;
    const double v = std::strtod(field.c_str(), &end);
    if (field.empty() || *end != '\0' || !std::isfinite(v)) {
      throw InvalidArgument("--camera-params = '" + text + "': '" + field +
                            "' is not a finite number (give 'f,cx,cy,...' in COLMAP's order)");
    }
    params.push_back(v);
    begin = comma + 1;
  }
  return params;
}

// --camera-model, --camera-params, --single-camera (colmap-db only).
ColmapCameraOptions CameraOptionsOf(const ExtractArgs& args, FeatureFormat format) {
  ColmapCameraOptions camera;
  const bool given =
      !args.camera_model.empty() || !args.camera_params.empty() || args.single_camera;
  if (format != FeatureFormat::kColmapDb) {
    if (given) {
      throw InvalidArgument(
          "--camera-model, --camera-params and --single-camera apply to --format colmap-db only");
    }
    return camera;
  }
  if (!args.camera_model.empty()) camera.model = args.camera_model;
  if (!args.camera_params.empty()) camera.params = ParseCameraParams(args.camera_params);
  camera.single_camera = args.single_camera;
  std::string error;
  if (!camera.Check(&error)) {
    throw InvalidArgument("--camera-model = '" + camera.model + "', --camera-params = '" +
                          args.camera_params + "': " + error);
  }
  return camera;
}

void RunExtract(const ExtractArgs& args) {
  RequireRange("--threads", args.threads, 1, kMaxExtractionThreads);
  RequireRange("--queue", args.queue, 0, kMaxExtractionQueue);
  RequireRange("--checkpoint-every", args.checkpoint_every, 0, 1e9);
  RequireRange("--checkpoint-seconds", args.checkpoint_seconds, 0, 1e9);
  if (!(args.descriptor_size > 0 && args.descriptor_size <= kMaxDescriptorKeypointSize)) {
    throw InvalidArgument("--descriptor-size = " + Decimal(args.descriptor_size) +
                          " is out of range (0, 1024] pixels");
  }
  if (args.max_pixels < 0) {
    throw InvalidArgument("--max-pixels = " + std::to_string(args.max_pixels) +
                          " must be >= 0 (0: the device limit)");
  }
  const ShardSpec shard = args.shard.empty() ? ShardSpec{} : ParseShard(args.shard, "--shard");
  const FeatureFormat format = ParseFeatureFormat(args.format);
  const bool colmap = format == FeatureFormat::kColmap || format == FeatureFormat::kColmapDb;
  const DescriptorKind descriptor_kind =
      ParseDescriptorKind(args.descriptor.empty() ? (colmap ? "sift" : "none") : args.descriptor);
  if (colmap && descriptor_kind == DescriptorKind::kNone) {
    throw InvalidArgument("--format " + ToString(format) +
                          " needs --descriptor sift or rootsift (COLMAP reads 128-D uint8 "
                          "descriptors)");
  }
  const ColmapCameraOptions camera = CameraOptionsOf(args, format);
  if (shard.sharded() && format == FeatureFormat::kColmapDb) {
    throw InvalidArgument(
        "--shard with --format colmap-db: a COLMAP database is one file that shards cannot share; "
        "extract the shards as hdf5, or run one process per database (docs/extraction.md)");
  }
  DetectorOptions detector_options;
  detector_options.kind = ParseDetectorKind(args.detector);
  detector_options.num_keypoints = args.num_keypoints;
  detector_options.nms_size = args.nms_size;
  detector_options.border = args.border;
  ApplyScoreThreshold(args.detector,
                      args.score_threshold,
                      &detector_options.score_threshold,
                      &detector_options.stability_saliency_threshold,
                      &detector_options.ness_saliency_threshold);
  detector_options.subpixel = !args.no_subpixel;
  detector_options.subpixel_method =
      args.subpixel_method == "tensor" ? SubpixelMethod::kTensor : SubpixelMethod::kNewton;
  detector_options.device = args.device;
  std::string model = args.model;
  DefaultModelFor(args.detector, &model);
  detector_options.model_path = model;
  util::ThrowIfInvalid(detector_options);
  DescriptorOptions descriptor_options;
  descriptor_options.kind = descriptor_kind;
  descriptor_options.keypoint_size = args.descriptor_size;
  util::ThrowIfInvalid(descriptor_options);
  ExtractionOptions options;
  options.threads = args.threads;
  options.queue_size = args.queue > 0 ? args.queue : 2 * args.threads;
  options.resume = args.resume;
  options.save_maps_dir = args.save_maps;
  options.draw_dir = args.draw;
  options.checkpoint_images = args.checkpoint_every;
  options.checkpoint_seconds = args.checkpoint_seconds;
  options.shared_output_folders = shard.sharded();
  util::ThrowIfInvalid(options);
  // --device all / a list: one detector (its own runtime and queue) per entry, resolved before
  // anything is written (docs/extraction.md section Several devices).
  const std::vector<DeviceInfo> devices = SelectDevices(args.device);

  ImageEnumerationOptions enumeration;
  enumeration.root = args.root;
  const std::vector<ImageEntry> all_images = EnumerateImages(args.inputs, enumeration);
  if (all_images.empty()) throw InvalidArgument("no images found in the inputs given");
  // --shard K/N: the images whose name hashes to K (docs/extraction.md, section Sharding). An
  // empty shard is no error: its (empty) output still tells `ness merge` the shard ran.
  const std::vector<ImageEntry> images = SelectShard(all_images, shard);
  if (shard.sharded()) {
    std::fprintf(stderr,
                 "ness extract: shard %s: %zu of the %zu image(s)\n",
                 ToString(shard).c_str(),
                 images.size(),
                 all_images.size());
  }

  FeatureWriterOptions writer_options;
  writer_options.format = format;
  writer_options.output = args.output.empty() ? DefaultOutput(format) : args.output;
  // hdf5: one file per shard, "features.1-of-3.h5"; colmap / npz: the shards share the folder.
  // (A directory is left as it is, for the writer's "is a directory" error.)
  std::error_code dir_ec;
  if (format == FeatureFormat::kHdf5 &&
      !std::filesystem::is_directory(writer_options.output, dir_ec)) {
    writer_options.output = ShardedOutputPath(writer_options.output, shard);
  }
  writer_options.shard = shard;
  writer_options.resume = args.resume;
  writer_options.camera = camera;
  writer_options.as_half = args.as_half;
  // The settings that shape the keypoints, recorded in the output and compared by --resume.
  const bool stability_detector =
      detector_options.kind == DetectorKind::kSsSt || detector_options.kind == DetectorKind::kRsSt;
  auto& settings = writer_options.attributes;
  settings = {{"detector", ToString(detector_options.kind)},
              {"num_keypoints", std::to_string(detector_options.num_keypoints)},
              {"nms_size", std::to_string(detector_options.nms_size)},
              {"border", std::to_string(detector_options.border)},
              {"score_threshold", Decimal(detector_options.score_threshold)},
              {"subpixel", detector_options.subpixel ? args.subpixel_method : "off"},
              {"descriptor", ToString(descriptor_kind)},
              {"descriptor_size", Decimal(descriptor_options.keypoint_size)},
              {"with_stability", args.with_stability || stability_detector ? "on" : "off"},
              {"producer", "ness extract " NESS_VERSION}};
  if (args.as_half) settings["precision"] = "float16";  // absent: float32 (older files too)
  if (detector_options.subpixel) {
    settings["subpixel_min_det"] = Decimal(detector_options.subpixel_min_det);
    settings["subpixel_min_rel_det"] = Decimal(detector_options.subpixel_min_rel_det);
  }
  if (detector_options.kind == DetectorKind::kNessSt) {
    settings["model_sha256"] = ModelFileSha256(model);
    settings["ness_saliency_threshold"] = Decimal(detector_options.ness_saliency_threshold);
  }
  if (stability_detector) {
    settings["stability_saliency_threshold"] =
        Decimal(detector_options.stability_saliency_threshold);
  }
  // The shard of an hdf5 output (`ness merge` compares every other setting); a colmap / npz
  // folder is shared by the shards, so its settings file cannot name one.
  if (shard.sharded() && format == FeatureFormat::kHdf5) settings["shard"] = ToString(shard);
  if (format == FeatureFormat::kColmapDb) {
    // The cameras are part of the database: --resume must make the same ones.
    settings["camera_model"] = camera.model;
    std::string params = "from the image size";
    if (!camera.params.empty()) {
      params.clear();
      for (double p : camera.params) {
        char buf[40];
        std::snprintf(buf, sizeof buf, "%.17g", p);
        params += (params.empty() ? "" : ",") + std::string(buf);
      }
    }
    settings["camera_params"] = params;
    settings["single_camera"] = camera.single_camera ? "on" : "off";
  }
  if (args.with_stability || stability_detector) {
    settings["stability_num_homographies"] =
        std::to_string(detector_options.stability.num_homographies);
    settings["stability_scale_factor"] = Decimal(detector_options.stability.scale_factor);
    settings["stability_seed"] = std::to_string(detector_options.stability.seed);
  }

  // The output first: it is locked and checked (settings when resuming, every path the run
  // would write) before the detector loads its kernels and model.
  for (const auto& input : args.inputs) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(input, ec)) options.protected_files.push_back(input);
  }
  if (!model.empty()) options.protected_files.push_back(model);
  auto writer = FeatureWriter::Create(writer_options);
  CheckExtractionOutputs(images, *writer, options);
  for (const auto& stale : writer->stale_files_removed()) {
    std::fprintf(stderr, "ness extract: removed %s (left by a run that ended)\n", stale.c_str());
  }

  // --with-stability: lambda (docs/algorithm.md section 5) of every output keypoint at its integer
  // pixel, with one fixed set of homographies (default StabilityOptions, seed 0) for every image.
  // SS-ST and RS-ST fill it themselves.
  const bool annotate_stability = args.with_stability && !stability_detector;
  std::vector<Homography> stability_homographies;
  if (annotate_stability) {
    stability_homographies = HomographySampler(detector_options.stability).Sample();
  }
  struct DeviceDetector {
    std::unique_ptr<Detector> detector;
    std::unique_ptr<StabilityScorer> scorer;
  };
  std::vector<DeviceDetector> detectors;
  for (const DeviceInfo& device : devices) {
    DetectorOptions on_device = detector_options;
    on_device.device = OptionsFor(args.device, device);
    DeviceDetector d;
    if (annotate_stability) {
      d.scorer = StabilityScorer::Create(detector_options.stability, on_device.device);
    }
    d.detector = Detector::Create(on_device);
    detectors.push_back(std::move(d));
  }
  // Any device may get any image: the smallest of their limits.
  PixelLimit device_limit;
  for (const auto& d : detectors) {
    const PixelLimit limit = MaxImagePixels(d.detector->device(), detector_options.kind);
    if (device_limit.reason.empty() || limit.pixels < device_limit.pixels) device_limit = limit;
  }
  const long long device_max_pixels = device_limit.pixels;
  const long long max_pixels =
      args.max_pixels > 0 ? std::min(args.max_pixels, device_max_pixels) : device_max_pixels;
  // The decoders refuse images whose header declares more pixels, before decoding them.
  options.load.max_pixels = max_pixels;
  options.load.max_pixels_name =
      max_pixels < device_max_pixels
          ? "the --max-pixels limit of " + std::to_string(max_pixels) + " pixels"
          : "the device limit of " + std::to_string(max_pixels) + " pixels (" +
                device_limit.reason + ")";
  options.load.accept_corrupt = args.accept_corrupt;
  // Every detector and descriptor works on grey. Drawings too (coloured circles over the grey
  // photo): the keypoints never depend on --draw.
  options.load.luminance_only = true;
  ProgressReporter progress(ProgressReporter::ParseMode(args.progress),
                            static_cast<int>(images.size()));
  std::string device_names;
  for (const auto& d : detectors) {
    device_names += (device_names.empty() ? "" : ", ") + d.detector->device().name;
  }
  std::fprintf(stderr,
               "ness extract: %zu image(s), detector %s (k = %d), descriptor %s, device%s %s\n",
               images.size(),
               ToString(detector_options.kind).c_str(),
               detector_options.num_keypoints,
               ToString(descriptor_kind).c_str(),
               detectors.size() > 1 ? "s" : "",
               device_names.c_str());

  auto check_size = [&](const cv::Mat& image) {
    const long long pixels = static_cast<long long>(image.cols) * image.rows;
    if (pixels > max_pixels) {
      const std::string size = "image " + std::to_string(image.cols) + " x " +
                               std::to_string(image.rows) + " (" + std::to_string(pixels) +
                               " pixels) is larger than ";
      if (max_pixels < device_max_pixels) {
        throw InvalidArgument(size + "the --max-pixels limit of " + std::to_string(max_pixels) +
                              " pixels; downscale it or raise the limit");
      }
      throw InvalidArgument(size + "the device limit of " + std::to_string(max_pixels) +
                            " pixels (" + device_limit.reason + "); downscale it");
    }
  };
  std::function<void(const cv::Mat&, ImageFeatures*)> describe;
  if (descriptor_kind != DescriptorKind::kNone) {
    describe = [&](const cv::Mat& image, ImageFeatures* features) {
      features->descriptors = ComputeDescriptors(image, features->keypoints, descriptor_options);
      features->descriptor_kind = ToString(descriptor_kind);
      // COLMAP's scale is the SIFT sigma; OpenCV's keypoint size is 2 sigma.
      features->keypoint_scale = descriptor_options.keypoint_size / 2.0f;
    };
  }
  ExtractionCallbacks callbacks;
  for (auto& d : detectors) {
    ExtractionWorker worker;
    worker.name =
        "#" + std::to_string(d.detector->device().index) + " " + d.detector->device().name;
    Detector* detector = d.detector.get();
    StabilityScorer* scorer = d.scorer.get();
    worker.detect = [&check_size, &stability_homographies, detector, scorer](const cv::Mat& image,
                                                                             bool keep_maps) {
      check_size(image);
      DetectOptions detect_options;
      detect_options.keep_maps = keep_maps;
      Detection detection = detector->Detect(image, detect_options);
      if (scorer) AnnotateStability(*scorer, image, &detection.keypoints, &stability_homographies);
      return detection;
    };
    worker.describe = describe;
    callbacks.workers.push_back(std::move(worker));
  }
  callbacks.progress = [&](const ExtractionProgress& p) {
    progress.Update(p.done, p.failed, p.seconds);
  };
  callbacks.on_error = [&](const std::string& message) {
    progress.Message("ness extract: error: " + message);
  };
  ExtractionSummary s;
  {
    const StopSignals stop;
    callbacks.cancel = stop.cancel();
    s = RunExtraction(images, *writer, options, callbacks);
  }
  progress.Finish(s.written + s.skipped + s.failed, s.failed, s.seconds);
  for (const auto& stale : s.stale_files_removed) {
    std::fprintf(stderr, "ness extract: removed %s (left by a run that ended)\n", stale.c_str());
  }
  std::string commit_error;  // after an output error committing may fail the same way
  try {
    writer->Commit();
  } catch (const Error& e) {
    if (s.output_error.empty()) throw;
    commit_error = e.what();
  }

  const double rate = s.seconds > 0 ? s.written / s.seconds : 0;
  std::printf(
      "extracted %d of %d images (%lld keypoints, %.1f per image), %d skipped (already in the "
      "output), %d failed, in %.2f s (%.2f images/s); output: %s\n",
      s.written,
      s.total,
      s.keypoints,
      s.written ? static_cast<double>(s.keypoints) / s.written : 0.0,
      s.skipped,
      s.failed,
      s.seconds,
      rate,
      writer_options.output.c_str());
  // Where the time went (ExtractionTimes): decoding overlaps the device; `waiting` is the
  // time the device sat idle for want of a decoded image.
  std::printf(
      "time: detect %.2f s, describe %.2f s, write %.2f s, waiting for decoded images %.2f s; "
      "decode %.2f s on %d thread(s), overlapped\n",
      s.times.detect,
      s.times.describe,
      s.times.write,
      s.times.wait,
      s.times.decode,
      options.threads);
  // Several devices: each one's share (ExtractionWorkerSummary).
  if (s.workers.size() > 1) {
    for (const auto& w : s.workers) {
      std::printf(
          "device %s: %d images (%d failed), detect %.2f s, describe %.2f s, waiting %.2f s\n",
          w.name.c_str(),
          w.images,
          w.failed,
          w.detect,
          w.describe,
          w.wait);
    }
  }
  std::fflush(stdout);
  if (!s.output_error.empty()) {
    const int left = s.total - s.written - s.skipped - s.failed;
    const std::string kept =
        commit_error.empty()
            ? "the output holds the " + std::to_string(s.written + s.skipped) + " finished ones"
            : "finishing the output failed too (" + commit_error +
                  "), it keeps its last checkpoint";
    throw Error("the output cannot take more (" + s.output_error + "); stopped with " +
                std::to_string(left) + " images left, " + kept +
                ": fix that (free space, a writable folder) and rerun with --resume");
  }
  if (s.cancelled) {
    StopSignals::ThrowInterrupted(s.total - s.written - s.skipped - s.failed, "images");
  }
  if (s.failed > 0) {
    throw Error(std::to_string(s.failed) + " of " + std::to_string(s.total) +
                " images failed (reasons above)");
  }
}

}  // namespace

void RegisterExtractCommand(CLI::App& app) {
  auto args = std::make_shared<ExtractArgs>();
  CLI::App* c = app.add_subcommand(
      "extract",
      "Detect keypoints (and descriptors) in images, directories (recursive) and list files");
  c->add_option("--detector", args->detector, "shi-tomasi|harris|doh|log|ss-st|rs-st|ness-st")
      ->capture_default_str();
  c->add_option("--num-keypoints,-k", args->num_keypoints, "keypoints per image (top k)")
      ->capture_default_str();
  c->add_option("--descriptor",
                args->descriptor,
                "none|sift|rootsift (default: sift for --format colmap / colmap-db, none "
                "otherwise)");
  c->add_option("--descriptor-size",
                args->descriptor_size,
                "cv::KeyPoint::size for SIFT in pixels, in (0, 1024] (the patch is 6x this)")
      ->capture_default_str();
  c->add_option("--format",
                args->format,
                "hdf5 (hloc layout)|colmap (text files)|colmap-db (a COLMAP 3.8 database)|npz")
      ->capture_default_str();
  c->add_option("--output,-o",
                args->output,
                "hdf5 or colmap-db file, or directory for colmap/npz (default: features.h5, "
                "database.db, features_colmap/, features_npz/)");
  c->add_option("--camera-model",
                args->camera_model,
                "colmap-db: SIMPLE_PINHOLE|PINHOLE|SIMPLE_RADIAL|RADIAL|OPENCV (default "
                "SIMPLE_RADIAL)");
  c->add_option("--camera-params",
                args->camera_params,
                "colmap-db: the model's parameters 'f,cx,cy,...' in COLMAP's order, pixels "
                "(default: focal 1.2 x max(width, height), principal point at the centre)");
  c->add_flag("--single-camera", args->single_camera, "colmap-db: one camera for all images");
  c->add_option("--root",
                args->root,
                "image names are paths relative to DIR; list files are read relative to it");
  c->add_option("--model",
                args->model,
                "ness-st: the NeSS U-Net weights (safetensors; default the shipped model)");
  c->add_option("--save-maps", args->save_maps, "write score maps as DIR/<name>.npy (float32 HxW)");
  c->add_option("--draw", args->draw, "write DIR/<name>.png with the keypoints drawn");
  c->add_flag("--with-stability", args->with_stability, "also compute the stability score");
  c->add_flag("--resume", args->resume, "skip images already in the output");
  c->add_option(
       "--checkpoint-every",
       args->checkpoint_every,
       "hdf5, colmap-db: copy the output into place every N images, so that a hard stop keeps "
       "them (0: off; at most ~5 % of the time; see --checkpoint-seconds)")
      ->capture_default_str();
  c->add_option("--checkpoint-seconds",
                args->checkpoint_seconds,
                "hdf5, colmap-db: ... or every T seconds, whichever comes first (0: off)")
      ->capture_default_str();
  c->add_flag("--as-half",
              args->as_half,
              "hdf5, npz: scores and descriptors as float16, as hloc's --as_half (keypoints stay "
              "float32)");
  c->add_flag("--accept-corrupt",
              args->accept_corrupt,
              "decode JPEGs with corrupt data as libjpeg does after a warning (damaged blocks "
              "grey) instead of refusing them");
  c->add_option("--threads", args->threads, "image decoding threads, in [1, 256]")
      ->capture_default_str();
  c->add_option(
      "--queue",
      args->queue,
      "decoded images buffered ahead, in [1, 1024] (default 2 x threads); with several devices "
      "also how far they run ahead of the writer");
  c->add_option("--nms-size", args->nms_size, "non-maximum suppression window (odd)")
      ->capture_default_str();
  c->add_option("--border", args->border, "no keypoint closer than this to an edge (pixels)")
      ->capture_default_str();
  AddScoreThresholdOption(c, &args->score_threshold);
  c->add_flag("--no-subpixel", args->no_subpixel, "keep keypoints at pixel centres");
  c->add_option(
       "--subpixel",
       args->subpixel_method,
       "newton (docs/algorithm.md section 4, default) | tensor (structure-tensor search, more "
       "accurate, slower; shi-tomasi and harris)")
      ->check(CLI::IsMember({"newton", "tensor"}));
  c->add_option("--max-pixels",
                args->max_pixels,
                "refuse images with more pixels than this, >= 0 (default 0: the device limit)");
  c->add_option("--progress", args->progress, "auto|bar|lines|none (auto: bar on a terminal)")
      ->capture_default_str();
  c->add_option("--shard",
                args->shard,
                "K/N: only the images whose name hashes to K of N (0 <= K < N); hdf5 writes "
                "<output stem>.K-of-N.h5 (join them with `ness merge`), colmap / npz write "
                "into the one folder (docs/extraction.md)");
  AddDeviceOptions(c, &args->device);
  c->add_option("inputs", args->inputs, "image files, directories and list files (.txt/.lst)")
      ->required();
  c->callback([args] { RunExtract(*args); });
}

}  // namespace ness::cli
