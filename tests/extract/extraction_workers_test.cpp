// SPDX-License-Identifier: MIT
// The extraction pipeline with several detecting workers (one per device,
// docs/extraction.md section Several devices): the output is the one-worker run's, image for
// image and in input order, however the images fall on the workers; each worker's share is
// counted; errors, cancel, a full disk and a worker's unexpected exception stop or continue
// the run as with one worker; bad worker lists are refused.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include "ness/error.hpp"
#include "ness/extraction.hpp"

#include "tests/extract/extraction_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;
using test::BrightestPixels;
using test::MakeCollection;
using test::MemoryWriter;
using ::testing::HasSubstr;

// A worker running BrightestPixels after sleeping `ms` milliseconds, counting its calls.
ExtractionWorker SleepyWorker(const std::string& name, int ms, std::atomic<int>* calls) {
  ExtractionWorker w;
  w.name = name;
  w.detect = [ms, calls](const cv::Mat& image, bool keep) {
    if (calls) ++*calls;
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    return BrightestPixels(image, keep);
  };
  w.describe = [](const cv::Mat&, ImageFeatures* f) {
    f->descriptors = cv::Mat(static_cast<int>(f->keypoints.size()), 4, CV_32F, cv::Scalar(1));
    f->descriptor_kind = "test";
  };
  return w;
}

void ExpectSameFeatures(const std::vector<ImageFeatures>& a, const std::vector<ImageFeatures>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].name, b[i].name) << i;
    EXPECT_EQ(a[i].width, b[i].width) << i;
    EXPECT_EQ(a[i].height, b[i].height) << i;
    ASSERT_EQ(a[i].keypoints.size(), b[i].keypoints.size()) << i;
    for (size_t k = 0; k < a[i].keypoints.size(); ++k) {
      EXPECT_EQ(a[i].keypoints[k].x, b[i].keypoints[k].x);
      EXPECT_EQ(a[i].keypoints[k].y, b[i].keypoints[k].y);
      EXPECT_EQ(a[i].keypoints[k].score, b[i].keypoints[k].score);
    }
    EXPECT_EQ(a[i].descriptors.rows, b[i].descriptors.rows) << i;
    EXPECT_EQ(a[i].descriptor_kind, b[i].descriptor_kind) << i;
  }
}

TEST(ExtractionWorkersTest, SeveralWorkersWriteWhatOneWrites) {
  const fs::path dir = test::ScratchDir();
  const auto images = MakeCollection(dir, 16);
  ExtractionOptions options;
  options.threads = 2;
  options.queue_size = 2;
  ExtractionCallbacks one;
  one.workers = {SleepyWorker("one", 0, nullptr)};
  MemoryWriter reference;
  const auto s1 = RunExtraction(images, reference, options, one);
  EXPECT_EQ(s1.written, 16);
  ASSERT_EQ(s1.workers.size(), 1u);
  EXPECT_EQ(s1.workers[0].images, 16);
  // A slow and a fast worker, then three: the images fall on them unevenly.
  for (int n : {2, 3}) {
    std::atomic<int> slow_calls{0};
    std::atomic<int> fast_calls{0};
    ExtractionCallbacks several;
    several.workers = {SleepyWorker("slow", 30, &slow_calls), SleepyWorker("fast", 1, &fast_calls)};
    if (n == 3) several.workers.push_back(SleepyWorker("third", 5, nullptr));
    MemoryWriter writer;
    const auto s = RunExtraction(images, writer, options, several);
    EXPECT_EQ(s.total, 17);
    EXPECT_EQ(s.written, 16);
    EXPECT_EQ(s.failed, 1);
    ASSERT_EQ(s.errors.size(), 1u);
    EXPECT_THAT(s.errors[0], HasSubstr("img_50_bad.png: not a recognised image format"));
    ExpectSameFeatures(writer.written, reference.written);
    ASSERT_EQ(s.workers.size(), static_cast<size_t>(n));
    EXPECT_EQ(s.workers[0].name, "slow");
    EXPECT_EQ(s.workers[1].name, "fast");
    int images_done = 0;
    for (const auto& w : s.workers) images_done += w.images;
    EXPECT_EQ(images_done, 16);
    EXPECT_EQ(s.workers[0].images, slow_calls.load());
    EXPECT_EQ(s.workers[1].images, fast_calls.load());
    EXPECT_GT(s.workers[0].images, 0);
    EXPECT_GT(s.workers[1].images, s.workers[0].images) << "the fast worker takes more";
    EXPECT_GE(s.times.detect, s.workers[0].images * 0.030);
  }
}

TEST(ExtractionWorkersTest, DetectionErrorsAreReportedInInputOrder) {
  const fs::path dir = test::ScratchDir();
  const auto images = MakeCollection(dir, 8);
  ExtractionCallbacks cb;
  cb.workers = {SleepyWorker("a", 2, nullptr), SleepyWorker("b", 3, nullptr)};
  for (auto& w : cb.workers) {
    w.detect = [](const cv::Mat& image, bool keep) {
      if (image.cols % 4 == 0) throw InvalidArgument("width divisible by 4 (test)");
      return BrightestPixels(image, keep);
    };
  }
  std::vector<std::string> messages;
  cb.on_error = [&](const std::string& m) { messages.push_back(m); };
  MemoryWriter writer;
  const auto s = RunExtraction(images, writer, {}, cb);
  // Widths 30, 32, ..., 44: 32, 36, 40, 44 fail; then the bad file.
  EXPECT_EQ(s.written, 4);
  EXPECT_EQ(s.failed, 5);
  ASSERT_EQ(messages.size(), 5u);
  EXPECT_THAT(messages[0], HasSubstr("img_01.png: width divisible by 4 (test)"));
  EXPECT_THAT(messages[3], HasSubstr("img_07.png: width divisible by 4 (test)"));
  EXPECT_THAT(messages[4], HasSubstr("img_50_bad.png"));
  EXPECT_EQ(s.workers[0].failed + s.workers[1].failed, 4);
  ASSERT_EQ(writer.written.size(), 4u);
  EXPECT_EQ(writer.written[0].name, "img_00.png");
  EXPECT_EQ(writer.written[3].name, "img_06.png");
}

TEST(ExtractionWorkersTest, ResumeAndCancelKeepAnInputOrderPrefix) {
  const fs::path dir = test::ScratchDir();
  const auto images = MakeCollection(dir, 10);
  std::atomic<bool> cancel{false};
  ExtractionCallbacks cb;
  cb.workers = {SleepyWorker("a", 5, nullptr), SleepyWorker("b", 5, nullptr)};
  cb.cancel = &cancel;
  cb.progress = [&](const ExtractionProgress& p) {
    if (p.done == 4) cancel = true;
  };
  MemoryWriter writer;
  writer.existing = {"img_01.png"};
  ExtractionOptions options;
  options.resume = true;
  const auto s = RunExtraction(images, writer, options, cb);
  EXPECT_TRUE(s.cancelled);
  EXPECT_EQ(s.skipped, 1);
  EXPECT_EQ(s.written, 3) << "the writer stops at the image after the cancel";
  ASSERT_EQ(writer.written.size(), 3u);
  EXPECT_EQ(writer.written[0].name, "img_00.png");
  EXPECT_EQ(writer.written[1].name, "img_02.png");
  EXPECT_EQ(writer.written[2].name, "img_03.png");
  int detected = 0;
  for (const auto& w : s.workers) detected += w.images;
  EXPECT_LT(detected, 9) << "no new image starts after the cancel";
}

// Fails every Write from the n-th on, as a full disk does.
class FullDiskWriter : public MemoryWriter {
 public:
  explicit FullDiskWriter(int n) : n_(n) {}
  void Write(const ImageFeatures& f) override {
    if (static_cast<int>(written.size()) + 1 >= n_) {
      throw IoError("out.h5: cannot write '" + f.name + "': No space left on device");
    }
    MemoryWriter::Write(f);
  }

 private:
  int n_;
};

TEST(ExtractionWorkersTest, AFullDiskStopsEveryWorker) {
  const fs::path dir = test::ScratchDir();
  const auto images = MakeCollection(dir, 12);
  std::atomic<int> calls{0};
  ExtractionCallbacks cb;
  cb.workers = {SleepyWorker("a", 5, &calls), SleepyWorker("b", 5, &calls)};
  ExtractionOptions options;
  options.queue_size = 1;
  FullDiskWriter writer(3);
  const auto s = RunExtraction(images, writer, options, cb);
  EXPECT_EQ(s.written, 2);
  EXPECT_EQ(s.failed, 1);
  EXPECT_THAT(s.output_error, HasSubstr("No space left on device"));
  // The three the writer took, and (workers - 1) + queue_size = 2 ahead of the last one.
  EXPECT_LE(calls.load(), 3 + 2);
}

TEST(ExtractionWorkersTest, AnUnexpectedExceptionOfAWorkerLeavesRunExtraction) {
  const fs::path dir = test::ScratchDir();
  const auto images = MakeCollection(dir, 6);
  ExtractionCallbacks cb;
  cb.workers = {SleepyWorker("a", 20, nullptr), SleepyWorker("b", 1, nullptr)};
  cb.workers[1].detect = [](const cv::Mat&, bool) -> Detection {
    throw std::runtime_error("driver exploded (test)");
  };
  MemoryWriter writer;
  try {
    RunExtraction(images, writer, {}, cb);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("driver exploded (test)"));
  }
}

TEST(ExtractionWorkersTest, BadWorkerListsAreRefused) {
  MemoryWriter writer;
  ExtractionCallbacks both;
  both.detect = BrightestPixels;
  both.workers = {SleepyWorker("a", 0, nullptr)};
  EXPECT_THROW(RunExtraction({}, writer, {}, both), InvalidArgument);
  ExtractionCallbacks no_detect;
  no_detect.workers = {SleepyWorker("a", 0, nullptr), ExtractionWorker{}};
  EXPECT_THROW(RunExtraction({}, writer, {}, no_detect), InvalidArgument);
  ExtractionCallbacks too_many;
  too_many.workers.assign(kMaxExtractionWorkers + 1, SleepyWorker("a", 0, nullptr));
  EXPECT_THROW(RunExtraction({}, writer, {}, too_many), InvalidArgument);
  too_many.workers.resize(kMaxExtractionWorkers);
  EXPECT_EQ(RunExtraction({}, writer, {}, too_many).workers.size(),
            static_cast<size_t>(kMaxExtractionWorkers));
}

}  // namespace
}  // namespace ness
