// SPDX-License-Identifier: MIT
// End-to-end extraction as `ness extract` runs it (RunExtraction: 2 decoder threads, HDF5
// output, SIFT descriptors) over 12 JPEGs made from data/images/building.jpg (flips and shifts
// of it) at 640 x 480 and 1920 x 1080, for Shi-Tomasi, SS-ST and NeSS-ST. Reports images per
// second and where the time went per image (ExtractionTimes): decode (on the decoder threads,
// overlapped), wait (the device idle for want of a decoded image), detect, describe, write.
// BM_DecodeShiTomasi: decode + Shi-Tomasi without a descriptor, ness against OpenCV.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "ness/descriptor.hpp"
#include "ness/detector.hpp"
#include "ness/extraction.hpp"
#include "ness/feature_io.hpp"
#include "ness/image_input.hpp"

#include "benchmarks/benchmark_util.hpp"

namespace {

namespace fs = std::filesystem;

constexpr int kImages = 12;

// A temporary folder removed at exit.
const fs::path& ScratchDir() {
  static const fs::path dir = [] {
    const fs::path d =
        fs::temp_directory_path() / ("ness-extract-bench." + std::to_string(getpid()));
    fs::create_directories(d);
    static const std::string removed = d.string();
    std::atexit([] {
      std::error_code ignored;
      fs::remove_all(removed, ignored);
    });
    return d;
  }();
  return dir;
}

// kImages JPEGs (quality 95) of the given size in their own folder, made once.
const std::vector<ness::ImageEntry>& Images(int width, int height) {
  static std::map<std::pair<int, int>, std::vector<ness::ImageEntry>> sets;
  auto& set = sets[{width, height}];
  if (set.empty()) {
    const fs::path dir = ScratchDir() / (std::to_string(width) + "x" + std::to_string(height));
    fs::create_directories(dir);
    const cv::Mat base = ness::bench::BuildingPhoto(width + 24, height + 24);
    for (int i = 0; i < kImages; ++i) {
      cv::Mat image = base(cv::Rect(2 * (i % 12), 2 * ((i * 5) % 12), width, height)).clone();
      if (i % 2 == 1) cv::flip(image, image, 1);
      cv::imwrite((dir / ("img_" + std::to_string(i) + ".jpg")).string(),
                  image,
                  {cv::IMWRITE_JPEG_QUALITY, 95});
    }
    set = ness::EnumerateImages({dir.string()});
  }
  return set;
}

ness::Detector& Det(ness::DetectorKind kind) {
  static std::map<ness::DetectorKind, std::unique_ptr<ness::Detector>> detectors;
  auto& d = detectors[kind];
  if (!d) {
    ness::DetectorOptions o;
    o.kind = kind;
    o.num_keypoints = 2048;
    if (kind == ness::DetectorKind::kNessSt) {
      const char* dir = std::getenv("NESS_SOURCE_DIR");
      o.model_path =
          std::string(dir ? dir : NESS_SOURCE_DIR_DEFAULT) + "/models/ness-st.safetensors";
    }
    d = ness::Detector::Create(o);
  }
  return *d;
}

// Args: width, height, detector (0 shi-tomasi, 1 ss-st, 2 ness-st).
void BM_Extract(benchmark::State& state) {
  const ness::DetectorKind kinds[] = {
      ness::DetectorKind::kShiTomasi, ness::DetectorKind::kSsSt, ness::DetectorKind::kNessSt};
  const ness::DetectorKind kind = kinds[state.range(2)];
  const auto& images = Images(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  ness::Detector& detector = Det(kind);
  detector.Detect(cv::imread(images[0].path, cv::IMREAD_COLOR));  // programs built, buffers made
  ness::DescriptorOptions describe_options;
  describe_options.kind = ness::DescriptorKind::kSift;
  ness::ExtractionCallbacks callbacks;
  callbacks.detect = [&](const cv::Mat& image, bool keep_maps) {
    ness::DetectOptions o;
    o.keep_maps = keep_maps;
    return detector.Detect(image, o);
  };
  callbacks.describe = [&](const cv::Mat& image, ness::ImageFeatures* features) {
    features->descriptors = ness::ComputeDescriptors(image, features->keypoints, describe_options);
    features->descriptor_kind = "sift";
  };
  ness::ExtractionOptions options;  // 2 decoder threads, as `ness extract`
  options.queue_size = 2 * options.threads;
  ness::ExtractionTimes sum;
  double seconds = 0;
  for (auto _ : state) {
    ness::FeatureWriterOptions w;
    w.output = (ScratchDir() / "features.h5").string();
    auto writer = ness::FeatureWriter::Create(w);
    const ness::ExtractionSummary s = ness::RunExtraction(images, *writer, options, callbacks);
    writer->Commit();
    if (s.written != kImages) {
      state.SkipWithError("an image failed");
      return;
    }
    seconds += s.seconds;
    sum.decode += s.times.decode;
    sum.wait += s.times.wait;
    sum.detect += s.times.detect;
    sum.describe += s.times.describe;
    sum.write += s.times.write;
  }
  const double per_image_ms = 1e3 / (static_cast<double>(state.iterations()) * kImages);
  state.counters["images_per_s"] = static_cast<double>(state.iterations()) * kImages / seconds;
  state.counters["decode_ms"] = sum.decode * per_image_ms;
  state.counters["wait_ms"] = sum.wait * per_image_ms;
  state.counters["detect_ms"] = sum.detect * per_image_ms;
  state.counters["describe_ms"] = sum.describe * per_image_ms;
  state.counters["write_ms"] = sum.write * per_image_ms;
  state.SetLabel(ness::ToString(kind));
}
BENCHMARK(BM_Extract)->Apply([](benchmark::internal::Benchmark* b) {
  ness::bench::AtImageSizes(b, {{0}, {1}, {2}});
});

// Decode + Shi-Tomasi (2048 keypoints) of the kImages JPEGs in one process, no descriptor:
// engine 0 is ness (RunExtraction as `ness extract --descriptor none`: 2 decoder threads
// beside the device, luminance-only JPEG decoding, HDF5 output), engine 1 OpenCV in the same
// process, one image after the other (cv::imread IMREAD_GRAYSCALE, which decodes luminance
// only too, then cv::goodFeaturesToTrack as BM_OpenCvGoodFeaturesToTrack of
// detector_benchmark: min-eigenvalue, 2048 corners, minDistance 3, qualityLevel 1e-6; OpenCV's
// own threads inside each call), engine 2 the same with the images spread over OpenCV's threads
// (cv::parallel_for_: what a user who wants every core does). The ratios of images_per_s are
// the end-to-end figures of benchmarks/README.md.
void BM_DecodeShiTomasi(benchmark::State& state) {
  const auto& images = Images(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  double seconds = 0;
  if (state.range(2) >= 1) {
    auto one = [&](int i) {
      const cv::Mat grey = cv::imread(images[i].path, cv::IMREAD_GRAYSCALE);
      std::vector<cv::Point2f> corners;
      cv::goodFeaturesToTrack(grey, corners, 2048, 1e-6, 3.0, cv::noArray(), 3, false);
      benchmark::DoNotOptimize(corners.data());
    };
    for (auto _ : state) {
      const auto start = std::chrono::steady_clock::now();
      if (state.range(2) == 1) {
        for (int i = 0; i < kImages; ++i) one(i);
      } else {
        cv::parallel_for_(cv::Range(0, kImages), [&](const cv::Range& r) {
          for (int i = r.start; i < r.end; ++i) one(i);
        });
      }
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    state.SetLabel(state.range(2) == 1 ? "opencv" : "opencv, images on OpenCV's threads");
  } else {
    ness::Detector& detector = Det(ness::DetectorKind::kShiTomasi);
    detector.Detect(cv::imread(images[0].path, cv::IMREAD_COLOR));  // programs built
    ness::ExtractionCallbacks callbacks;
    callbacks.detect = [&](const cv::Mat& image, bool keep_maps) {
      ness::DetectOptions o;
      o.keep_maps = keep_maps;
      return detector.Detect(image, o);
    };
    ness::ExtractionOptions options;
    options.queue_size = 2 * options.threads;
    options.load.luminance_only = true;  // as `ness extract`
    for (auto _ : state) {
      const auto start = std::chrono::steady_clock::now();  // the output's open and commit too
      ness::FeatureWriterOptions w;
      w.output = (ScratchDir() / "decode-detect.h5").string();
      auto writer = ness::FeatureWriter::Create(w);
      const ness::ExtractionSummary s = ness::RunExtraction(images, *writer, options, callbacks);
      writer->Commit();
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (s.written != kImages) {
        state.SkipWithError("an image failed");
        return;
      }
    }
    state.SetLabel("ness");
  }
  state.counters["images_per_s"] = static_cast<double>(state.iterations()) * kImages / seconds;
}
BENCHMARK(BM_DecodeShiTomasi)->Apply([](benchmark::internal::Benchmark* b) {
  ness::bench::AtImageSizes(b, {{0}, {1}, {2}});
});

}  // namespace

BENCHMARK_MAIN();
