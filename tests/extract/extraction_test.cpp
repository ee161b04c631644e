// SPDX-License-Identifier: MIT
// The extraction pipeline with a simple deterministic detector (the brightest pixels) and an
// in-memory writer: input order kept for any thread count, per-image errors counted without
// stopping the run, resume, cancellation, score maps and drawings; the output paths checked
// before any work (never over an input, never outside their folders, never colliding).
#include "ness/extraction.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "ness/error.hpp"

#include "tests/extract/extraction_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;
using test::BrightestPixels;
using test::MakeCollection;
using test::MemoryWriter;
using ::testing::HasSubstr;

TEST(ExtractionTest, OrderAndResultsDoNotDependOnThreads) {
  const fs::path dir = test::ScratchDir();
  const auto images = MakeCollection(dir, 12);
  ASSERT_EQ(images.size(), 13u);
  ExtractionCallbacks cb;
  cb.detect = BrightestPixels;
  std::vector<std::vector<ImageFeatures>> runs;
  for (int threads : {1, 2, 5}) {
    MemoryWriter writer;
    ExtractionOptions options;
    options.threads = threads;
    options.queue_size = threads == 5 ? 1 : 3;
    const auto s = RunExtraction(images, writer, options, cb);
    EXPECT_EQ(s.total, 13);
    EXPECT_EQ(s.written, 12);
    EXPECT_EQ(s.failed, 1);
    EXPECT_EQ(s.keypoints, 120);
    ASSERT_EQ(s.errors.size(), 1u);
    EXPECT_THAT(s.errors[0], HasSubstr("img_50_bad.png: not a recognised image format"));
    runs.push_back(writer.written);
  }
  for (const auto& run : runs) {
    ASSERT_EQ(run.size(), 12u);
    for (size_t i = 0; i < run.size(); ++i) {
      EXPECT_EQ(run[i].name, images[i].name);
      EXPECT_EQ(run[i].width, 30 + 2 * static_cast<int>(i));
      ASSERT_EQ(run[i].keypoints.size(), runs[0][i].keypoints.size());
      for (size_t k = 0; k < run[i].keypoints.size(); ++k) {
        EXPECT_EQ(run[i].keypoints[k].x, runs[0][i].keypoints[k].x);
        EXPECT_EQ(run[i].keypoints[k].y, runs[0][i].keypoints[k].y);
      }
    }
  }
}

TEST(ExtractionTest, TimesSplitTheRunIntoItsParts) {
  // Callbacks that sleep known times: each part gets at least its sleeps; a detector slower than
  // decoding leaves the calling thread (nearly) never waiting after the first image.
  const fs::path dir = test::ScratchDir();
  const auto images = MakeCollection(dir, 6);
  ExtractionCallbacks cb;
  cb.detect = [](const cv::Mat& m, bool keep) {
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
    return BrightestPixels(m, keep);
  };
  cb.describe = [](const cv::Mat&, ImageFeatures*) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  };
  MemoryWriter writer;
  const auto s = RunExtraction(images, writer, {}, cb);
  ASSERT_EQ(s.written, 6);
  EXPECT_GE(s.times.detect, 6 * 0.040);
  EXPECT_GE(s.times.describe, 6 * 0.010);
  EXPECT_LT(s.times.describe, s.times.detect);
  EXPECT_GT(s.times.decode, 0);
  EXPECT_GE(s.times.wait, 0);
  EXPECT_GE(s.times.write, 0);
  EXPECT_LE(s.times.wait + s.times.detect + s.times.describe + s.times.write, s.seconds);
}

TEST(ExtractionTest, ErrorsAreReportedAndTheRestIsProcessed) {
  const fs::path dir = test::ScratchDir();
  auto images = MakeCollection(dir, 3);
  images.push_back({(dir / "gone.png").string(), "gone.png", "listed in l.txt:4 but missing"});
  ExtractionCallbacks cb;
  int calls = 0;
  cb.detect = [&](const cv::Mat& m, bool keep) {
    if (++calls == 2) throw InvalidArgument("image too large for the device (test)");
    return BrightestPixels(m, keep);
  };
  std::vector<std::string> messages;
  cb.on_error = [&](const std::string& m) { messages.push_back(m); };
  MemoryWriter writer;
  const auto s = RunExtraction(images, writer, {}, cb);
  EXPECT_EQ(s.written, 2);
  EXPECT_EQ(s.failed, 3);
  ASSERT_EQ(messages.size(), 3u);
  EXPECT_THAT(messages[0], HasSubstr("img_01.png: image too large for the device (test)"));
  EXPECT_THAT(messages[1], HasSubstr("img_50_bad.png: not a recognised image format"));
  EXPECT_THAT(messages[2], HasSubstr("gone.png: listed in l.txt:4 but missing"));
}

TEST(ExtractionTest, ResumeSkipsImagesAlreadyWritten) {
  const fs::path dir = test::ScratchDir();
  const auto images = MakeCollection(dir, 4);
  MemoryWriter writer;
  writer.existing = {"img_00.png", "img_02.png"};
  ExtractionCallbacks cb;
  int calls = 0;
  cb.detect = [&](const cv::Mat& m, bool keep) {
    ++calls;
    return BrightestPixels(m, keep);
  };
  ExtractionOptions options;
  options.resume = true;
  const auto s = RunExtraction(images, writer, options, cb);
  EXPECT_EQ(s.skipped, 2);
  EXPECT_EQ(s.written, 2);
  EXPECT_EQ(calls, 2);
  ASSERT_EQ(writer.written.size(), 2u);
  EXPECT_EQ(writer.written[0].name, "img_01.png");
  EXPECT_EQ(writer.written[1].name, "img_03.png");
}

TEST(ExtractionTest, CancelStopsBeforeTheNextImage) {
  const fs::path dir = test::ScratchDir();
  const auto images = MakeCollection(dir, 6);
  std::atomic<bool> cancel{false};
  ExtractionCallbacks cb;
  cb.detect = BrightestPixels;
  cb.cancel = &cancel;
  std::vector<int> done;
  cb.progress = [&](const ExtractionProgress& p) {
    done.push_back(p.done);
    EXPECT_EQ(p.total, 7);
    if (p.done == 2) cancel = true;
  };
  MemoryWriter writer;
  const auto s = RunExtraction(images, writer, {}, cb);
  EXPECT_TRUE(s.cancelled);
  EXPECT_EQ(s.written, 2);
  EXPECT_EQ(done, (std::vector<int>{1, 2}));
}

TEST(ExtractionTest, SavesMapsAndDrawings) {
  const fs::path dir = test::ScratchDir();
  fs::create_directories(dir / "in" / "sub");
  cv::Mat m(9, 11, CV_8UC1, cv::Scalar(7));
  m.at<uint8_t>(4, 5) = 200;
  cv::imwrite((dir / "in" / "sub" / "x.pgm").string(), m);
  const auto images = EnumerateImages({(dir / "in").string()});
  ExtractionOptions options;
  options.save_maps_dir = (dir / "maps").string();
  options.draw_dir = (dir / "draw").string();
  ExtractionCallbacks cb;
  cb.detect = BrightestPixels;
  MemoryWriter writer;
  const auto s = RunExtraction(images, writer, options, cb);
  EXPECT_EQ(s.written, 1);
  EXPECT_TRUE(fs::exists(dir / "maps" / "sub" / "x.pgm.npy"));
  const cv::Mat drawn = cv::imread((dir / "draw" / "sub" / "x.png").string());
  EXPECT_EQ(drawn.cols, 11);
  EXPECT_EQ(drawn.rows, 9);
  EXPECT_EQ(writer.written[0].keypoints[0].x, 5.5f);
  EXPECT_EQ(writer.written[0].keypoints[0].y, 4.5f);
}

// The PID of a process that has ended (a child that exited at once).
long EndedPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  int status = 0;
  ::waitpid(child, &status, 0);
  return child;
}

TEST(ExtractionTest, ASharedFolderLosesOnlyTheRunsOwnStaleFiles) {
  const fs::path dir = test::ScratchDir();
  fs::create_directories(dir / "in" / "sub");
  cv::imwrite((dir / "in" / "sub" / "x.pgm").string(), cv::Mat(9, 11, CV_8UC1, cv::Scalar(7)));
  const auto images = EnumerateImages({(dir / "in").string()});
  const std::string pid = std::to_string(EndedPid());
  // Left by ended runs: of this run's image, and of an image another shard (on another
  // machine, where the PID may be alive) writes.
  const std::vector<fs::path> own = {dir / "maps" / "sub" / ("x.pgm.npy.tmp." + pid + ".0"),
                                     dir / "draw" / "sub" / ("x.png.tmp." + pid + ".0")};
  const std::vector<fs::path> other = {dir / "maps" / "sub" / ("y.pgm.npy.tmp." + pid + ".0"),
                                       dir / "draw" / ("z.png.tmp." + pid + ".0")};
  for (const auto& p : own) test::WriteFile(p, "x");
  for (const auto& p : other) test::WriteFile(p, "x");
  ExtractionOptions options;
  options.save_maps_dir = (dir / "maps").string();
  options.draw_dir = (dir / "draw").string();
  options.shared_output_folders = true;
  ExtractionCallbacks cb;
  cb.detect = BrightestPixels;
  MemoryWriter writer;
  auto s = RunExtraction(images, writer, options, cb);
  EXPECT_EQ(s.stale_files_removed.size(), 2u);
  for (const auto& p : own) EXPECT_FALSE(fs::exists(p)) << p;
  for (const auto& p : other) EXPECT_TRUE(fs::exists(p)) << p;
  options.shared_output_folders = false;  // a folder of its own: every stale file goes
  s = RunExtraction(images, writer, options, cb);
  EXPECT_EQ(s.stale_files_removed.size(), 2u);
  for (const auto& p : other) EXPECT_FALSE(fs::exists(p)) << p;
}

// The InvalidArgument message of RunExtraction, or "" when it runs.
std::string RunError(const std::vector<ImageEntry>& images,
                     const ExtractionOptions& options,
                     MemoryWriter* writer,
                     int* detections = nullptr) {
  ExtractionCallbacks cb;
  cb.detect = [&](const cv::Mat& m, bool keep) {
    if (detections) ++*detections;
    return BrightestPixels(m, keep);
  };
  try {
    RunExtraction(images, *writer, options, cb);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(ExtractionTest, DrawingsNeverReplaceInputs) {
  const fs::path dir = test::ScratchDir();
  cv::Mat m(9, 11, CV_8UC3, cv::Scalar(7, 8, 9));
  fs::create_directories(dir / "same");
  ASSERT_TRUE(cv::imwrite((dir / "same" / "a.png").string(), m));
  const std::string before = test::ReadFile(dir / "same" / "a.png");
  const auto images = EnumerateImages({(dir / "same").string()});
  ExtractionOptions options;
  options.draw_dir = (dir / "same").string();  // the drawing of a.png would be same/a.png
  MemoryWriter writer;
  int detections = 0;
  const std::string error = RunError(images, options, &writer, &detections);
  EXPECT_THAT(error,
              HasSubstr("the drawing of 'a.png' (" + (dir / "same" / "a.png").string() +
                        ") would replace the input"));
  EXPECT_EQ(detections, 0);  // refused before any work
  EXPECT_EQ(test::ReadFile(dir / "same" / "a.png"), before);
  // Score maps into the input folder: a.png.npy is no input, so that is allowed.
  options.draw_dir.clear();
  options.save_maps_dir = (dir / "same").string();
  EXPECT_EQ(RunError(images, options, &writer), "");
  EXPECT_TRUE(fs::exists(dir / "same" / "a.png.npy"));
}

TEST(ExtractionTest, CollidingOutputNamesAreRefused) {
  const fs::path dir = test::ScratchDir();
  fs::create_directories(dir / "in");
  cv::Mat m(9, 11, CV_8UC3, cv::Scalar(7, 8, 9));
  ASSERT_TRUE(cv::imwrite((dir / "in" / "x.png").string(), m));
  ASSERT_TRUE(cv::imwrite((dir / "in" / "x.jpg").string(), m));
  const auto images = EnumerateImages({(dir / "in").string()});
  ExtractionOptions options;
  options.draw_dir = (dir / "draw").string();
  MemoryWriter writer;
  EXPECT_THAT(RunError(images, options, &writer),
              HasSubstr("the drawing of 'x.png' and the drawing of 'x.jpg' would both be " +
                        (dir / "draw" / "x.png").string()));
  EXPECT_FALSE(fs::exists(dir / "draw"));
  // A drawing that needs a folder where another drawing is a file: a.jpg -> a.png, and
  // a.png/b.jpg -> a.png/b.png.
  fs::create_directories(dir / "in2" / "a.png");
  ASSERT_TRUE(cv::imwrite((dir / "in2" / "a.jpg").string(), m));
  ASSERT_TRUE(cv::imwrite((dir / "in2" / "a.png" / "b.jpg").string(), m));
  EXPECT_THAT(RunError(EnumerateImages({(dir / "in2").string()}), options, &writer),
              HasSubstr("inside the drawing of 'a.jpg'"));
}

TEST(ExtractionTest, OutputsStayInsideTheirFolders) {
  const fs::path dir = test::ScratchDir();
  fs::create_directories(dir / "in" / "sub");
  fs::create_directories(dir / "elsewhere");
  cv::Mat m(9, 11, CV_8UC3, cv::Scalar(7, 8, 9));
  ASSERT_TRUE(cv::imwrite((dir / "in" / "sub" / "a.png").string(), m));
  const auto images = EnumerateImages({(dir / "in").string()});
  // A symlinked folder inside the drawing folder leads out of it.
  fs::create_directories(dir / "draw");
  fs::create_directory_symlink(dir / "elsewhere", dir / "draw" / "sub");
  ExtractionOptions options;
  options.draw_dir = (dir / "draw").string();
  MemoryWriter writer;
  EXPECT_THAT(RunError(images, options, &writer), HasSubstr("lies outside " + options.draw_dir));
  EXPECT_TRUE(fs::is_empty(dir / "elsewhere"));
  // Names made by hand (library use) that leave the folder are refused too.
  const std::vector<ImageEntry> evil = {
      {(dir / "in" / "sub" / "a.png").string(), "../evil.png", ""}};
  options.draw_dir = (dir / "draw2").string();
  EXPECT_THAT(RunError(evil, options, &writer), HasSubstr("invalid image name '../evil.png'"));
  EXPECT_FALSE(fs::exists(dir / "evil.png"));
}

// Fails every Write from the n-th on, as a full disk does.
class FullDiskWriter : public MemoryWriter {
 public:
  explicit FullDiskWriter(int n) : n_(n) {}
  void Write(const ImageFeatures& f) override {
    if (static_cast<int>(written.size()) + 1 >= n_) {
      throw IoError("out.h5: cannot write the datasets of '" + f.name +
                    "': No space left on device");
    }
    MemoryWriter::Write(f);
  }

 private:
  int n_;
};

TEST(ExtractionTest, AnOutputThatCannotBeWrittenStopsTheRun) {
  const fs::path dir = test::ScratchDir();
  const auto images = MakeCollection(dir, 6);
  FullDiskWriter writer(3);
  int detections = 0;
  ExtractionCallbacks cb;
  cb.detect = [&](const cv::Mat& m, bool keep) {
    ++detections;
    return BrightestPixels(m, keep);
  };
  const auto s = RunExtraction(images, writer, {}, cb);
  EXPECT_EQ(s.written, 2);
  EXPECT_EQ(s.failed, 1);
  EXPECT_EQ(detections, 3);  // not one image more after the failure
  EXPECT_THAT(s.output_error, HasSubstr("No space left on device"));
}

TEST(ExtractionTest, OptionsAreChecked) {
  ExtractionOptions options;
  options.threads = 0;
  std::string error;
  EXPECT_FALSE(options.Check(&error));
  EXPECT_THAT(error, HasSubstr("threads"));
  MemoryWriter writer;
  EXPECT_THROW(RunExtraction({}, writer, options, {}), InvalidArgument);
  EXPECT_THROW(RunExtraction({}, writer, {}, {}), InvalidArgument);  // no detect
}

}  // namespace
}  // namespace ness
