// SPDX-License-Identifier: MIT
// Tests of the training batch scheduler: crop content and colour conversion against OpenCV,
// determinism across worker counts and resume points, epoch coverage, bounded memory, stop /
// shutdown without deadlock, small-image policy, bad images reported clearly, wait measurement.
#include "libness/src/training/batch_scheduler.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <map>
#include <thread>

#include "ness/error.hpp"

#include "libness/src/training/image_list.hpp"
#include "tests/libness/training/training_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness::training {
namespace {

using namespace std::chrono_literals;

BatchSchedulerOptions SmallOptions(int workers) {
  BatchSchedulerOptions o;
  o.crop_size = 48;
  o.batch_size = 3;
  o.num_workers = workers;
  o.queue_capacity = 2;
  o.seed = 1234;
  return o;
}

std::vector<TrainingBatch> Collect(const std::vector<std::string>& images,
                                   BatchSchedulerOptions o,
                                   int count) {
  BatchScheduler s(images, o);
  std::vector<TrainingBatch> out;
  for (int i = 0; i < count; ++i) out.push_back(s.Next());
  return out;
}

void ExpectSameBatch(const TrainingBatch& a, const TrainingBatch& b) {
  ASSERT_EQ(a.iteration, b.iteration);
  ASSERT_EQ(a.rgb, b.rgb);  // bitwise
  ASSERT_EQ(a.grey, b.grey);
  for (size_t s = 0; s < a.origins.size(); ++s) {
    EXPECT_EQ(a.origins[s].image_index, b.origins[s].image_index);
    EXPECT_EQ(a.origins[s].x0, b.origins[s].x0);
    EXPECT_EQ(a.origins[s].y0, b.origins[s].y0);
  }
}

TEST(BatchScheduler, CropMatchesImageAndGreyFormula) {
  auto images = test::ScratchSyntheticImages(5, 60);
  auto batches = Collect(images, SmallOptions(2), 2);
  for (const auto& b : batches) {
    ASSERT_EQ(b.batch_size, 3);
    ASSERT_EQ(b.rgb.size(), 3u * 3 * 48 * 48);
    for (int s = 0; s < 3; ++s) {
      const auto& o = b.origins[s];
      cv::Mat bgr = cv::imread(images[o.image_index], cv::IMREAD_COLOR);
      ASSERT_DOUBLE_EQ(o.scale, 1.0);
      ASSERT_LE(o.x0 + 48, bgr.cols);
      ASSERT_LE(o.y0 + 48, bgr.rows);
      for (int y = 0; y < 48; y += 7) {
        for (int x = 0; x < 48; x += 5) {
          cv::Vec3b p = bgr.at<cv::Vec3b>(o.y0 + y, o.x0 + x);
          const size_t plane = 48 * 48, i = y * 48 + x;
          const float r = b.rgb[(s * 3 + 0) * plane + i], g = b.rgb[(s * 3 + 1) * plane + i],
                      bl = b.rgb[(s * 3 + 2) * plane + i];
          EXPECT_NEAR(r, p[2] / 255.0, 1e-6);
          EXPECT_NEAR(g, p[1] / 255.0, 1e-6);
          EXPECT_NEAR(bl, p[0] / 255.0, 1e-6);
          EXPECT_NEAR(
              b.grey[s * plane + i], (0.299 * p[2] + 0.587 * p[1] + 0.114 * p[0]) / 255.0, 1e-6);
        }
      }
    }
  }
}

TEST(BatchScheduler, DeterministicAcrossWorkerCounts) {
  auto images = test::ScratchSyntheticImages(7, 56);
  auto ref = Collect(images, SmallOptions(1), 8);
  for (int workers : {2, 4}) {
    auto got = Collect(images, SmallOptions(workers), 8);
    for (int i = 0; i < 8; ++i) {
      SCOPED_TRACE("workers " + std::to_string(workers) + " batch " + std::to_string(i));
      ExpectSameBatch(ref[i], got[i]);
    }
  }
  // A different seed gives a different order or different crops.
  auto o = SmallOptions(2);
  o.seed = 99;
  auto other = Collect(images, o, 2);
  EXPECT_NE(other[0].rgb, ref[0].rgb);
}

// Photometric augmentation: every crop is the clean crop under its drawn gain / gamma / bias
// (plus noise of the drawn sigma), clamped to [0, 1]; grey follows the changed RGB; the same
// seed gives the same batches for any worker count; strength 0 leaves the crops unchanged.
TEST(BatchScheduler, PhotometricJitterIsSeededAndMatchesItsFormula) {
  auto images = test::ScratchSyntheticImages(5, 60);
  const auto clean = Collect(images, SmallOptions(1), 3);
  auto o = SmallOptions(1);
  o.photometric = 0.8f;
  const auto jittered = Collect(images, o, 3);
  o.num_workers = 3;
  const auto again = Collect(images, o, 3);
  const size_t plane = 48 * 48;
  int noisy_samples = 0;
  for (int b = 0; b < 3; ++b) {
    ExpectSameBatch(jittered[b], again[b]);
    ASSERT_NE(jittered[b].rgb, clean[b].rgb);
    for (int s = 0; s < 3; ++s) {
      const long long g = b * 3LL + s;
      const PhotometricJitter j = PhotometricJitter::Draw(0.8f, o.seed, g);
      EXPECT_GE(j.gain, std::exp(-0.4f) - 1e-6f);
      EXPECT_LE(j.gain, std::exp(0.4f) + 1e-6f);
      EXPECT_LE(std::abs(j.bias), 0.08f + 1e-6f);
      EXPECT_LE(j.sigma, 0.016f + 1e-6f);
      double err2 = 0;
      for (size_t i = 0; i < 3 * plane; ++i) {
        const size_t e = s * 3 * plane + i;
        const float v = jittered[b].rgb[e];
        ASSERT_GE(v, 0.0f);
        ASSERT_LE(v, 1.0f);
        const double expect = std::min(
            1.0, std::max(0.0, j.gain * std::pow(double(clean[b].rgb[e]), j.gamma) + j.bias));
        if (expect > 0.05 && expect < 0.95) err2 += (v - expect) * (v - expect);
      }
      // The residual is the noise: its RMS is sigma (within sampling error and clamping).
      const double rms = std::sqrt(err2 / (3 * plane));
      EXPECT_LE(rms, j.sigma * 1.2 + 1e-5);
      if (j.sigma > 0.004) {
        EXPECT_GE(rms, j.sigma * 0.5);
        ++noisy_samples;
      }
      for (size_t i = 0; i < plane; i += 97) {
        const float* rgb = jittered[b].rgb.data() + s * 3 * plane;
        EXPECT_NEAR(jittered[b].grey[s * plane + i],
                    0.299 * rgb[i] + 0.587 * rgb[plane + i] + 0.114 * rgb[2 * plane + i],
                    1e-6);
      }
    }
  }
  EXPECT_GT(noisy_samples, 0);
  o.photometric = 1.5f;
  std::string error;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("photometric"), std::string::npos);
}

TEST(BatchScheduler, ResumeAtIterationGivesTheSameBatches) {
  auto images = test::ScratchSyntheticImages(5, 56);
  auto ref = Collect(images, SmallOptions(2), 7);
  auto o = SmallOptions(3);
  o.first_iteration = 4;
  auto got = Collect(images, o, 3);
  for (int i = 0; i < 3; ++i) ExpectSameBatch(ref[4 + i], got[i]);
}

TEST(BatchScheduler, EveryEpochVisitsEveryImageOnce) {
  auto images = test::ScratchSyntheticImages(6, 50);
  auto o = SmallOptions(2);  // batch 3: two batches per epoch of 6
  auto batches = Collect(images, o, 6);
  std::vector<std::vector<int>> epoch_orders;
  for (int e = 0; e < 3; ++e) {
    std::map<int, int> seen;
    std::vector<int> order;
    for (int b = 2 * e; b < 2 * e + 2; ++b) {
      for (const auto& org : batches[b].origins) {
        seen[org.image_index]++;
        order.push_back(org.image_index);
      }
    }
    EXPECT_EQ(seen.size(), 6u) << "epoch " << e;
    epoch_orders.push_back(order);
  }
  EXPECT_TRUE(epoch_orders[0] != epoch_orders[1] || epoch_orders[1] != epoch_orders[2])
      << "epochs should be reshuffled";
}

TEST(BatchScheduler, MemoryIsBoundedBySlowConsumer) {
  auto images = test::ScratchSyntheticImages(4, 50);
  auto o = SmallOptions(3);
  o.queue_capacity = 2;
  BatchScheduler s(images, o);
  for (int i = 0; i < 6; ++i) {
    auto batch = s.Next();
    std::this_thread::sleep_for(40ms);  // workers are faster than this consumer
  }
  const auto st = s.stats();
  // Queued + being built + the one the consumer holds.
  EXPECT_LE(st.max_alive, o.queue_capacity + o.num_workers + 1);
  EXPECT_GE(st.max_alive, o.queue_capacity);  // it did prefetch
  EXPECT_EQ(st.batches, 6);
}

TEST(BatchScheduler, StopAndDestroyWithBlockedWorkersDoNotDeadlock) {
  auto images = test::ScratchSyntheticImages(4, 50);
  auto done = std::async(std::launch::async, [&] {
    for (int round = 0; round < 5; ++round) {
      auto o = SmallOptions(4);
      o.queue_capacity = 1;
      BatchScheduler s(images, o);
      if (round % 2) s.Next();
      std::this_thread::sleep_for(20ms);  // workers fill the queue and block in Push / turn wait
      if (round == 4) {
        s.Stop();
        s.Stop();
        EXPECT_THROW(s.Next(), InvalidArgument);
      }
    }  // destructor stops and joins
  });
  ASSERT_EQ(done.wait_for(20s), std::future_status::ready) << "scheduler shutdown deadlocked";
}

TEST(BatchScheduler, EndIterationStopsPrefetching) {
  auto images = test::ScratchSyntheticImages(3, 50);
  auto o = SmallOptions(2);
  o.end_iteration = 2;
  BatchScheduler s(images, o);
  s.Next();
  s.Next();
  EXPECT_THROW(s.Next(), InvalidArgument);
}

TEST(BatchScheduler, SmallImagesAreUpscaledOrRejected) {
  auto dir = test::ScratchDir();
  std::vector<std::string> images = {test::WriteSyntheticImage(dir / "small.png", 30, 20, 5)};
  auto o = SmallOptions(1);
  o.batch_size = 1;
  auto b = Collect(images, o, 1)[0];
  EXPECT_NEAR(b.origins[0].scale, 48.0 / 20.0, 1e-12);
  EXPECT_EQ(b.grey.size(), 48u * 48);
  o.small_images = SmallImagePolicy::kError;
  BatchScheduler s(images, o);
  try {
    s.Next();
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("small.png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("smaller than the crop"), std::string::npos);
  }
}

TEST(BatchScheduler, BadImageIsReportedWithItsPath) {
  auto dir = test::ScratchDir();
  auto images = test::WriteSyntheticImages(dir, 3, 50);
  images.push_back(test::WriteCorruptImage(dir / "broken.jpg"));
  auto o = SmallOptions(2);
  o.batch_size = 4;  // every batch holds every image once
  {
    BatchScheduler s(images, o);
    try {
      s.Next();
      FAIL() << "expected IoError";
    } catch (const IoError& e) {
      EXPECT_NE(std::string(e.what()).find("broken.jpg"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("batch 0"), std::string::npos) << e.what();
    }
  }
  o.skip_bad_images = true;
  auto a = Collect(images, o, 3);
  o.num_workers = 1;
  BatchScheduler s(images, o);
  for (int i = 0; i < 3; ++i) {
    auto b = s.Next();
    ExpectSameBatch(a[i], b);
    for (const auto& org : b.origins) EXPECT_NE(org.image_index, 3);
  }
  ASSERT_EQ(s.bad_images().size(), 1u);
  EXPECT_NE(s.bad_images()[0].find("broken.jpg"), std::string::npos);
}

TEST(BatchScheduler, MeasuresConsumerWait) {
  auto images = test::ScratchSyntheticImages(3, 50);
  auto o = SmallOptions(2);
  BatchScheduler s(images, o);
  s.Next();  // right after start: waits for the first decode
  EXPECT_GT(s.stats().wait_seconds, 0.0);
  std::this_thread::sleep_for(300ms);  // the queue fills meanwhile
  s.Next();
  EXPECT_LT(s.stats().last_wait_seconds, 0.05);
  EXPECT_GT(s.stats().build_seconds, 0.0);
}

TEST(BatchScheduler, RejectsBadOptions) {
  BatchSchedulerOptions o;
  std::string error;
  o.crop_size = 0;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("crop_size"), std::string::npos);
  EXPECT_THROW(BatchScheduler({"x.png"}, o), InvalidArgument);
  EXPECT_THROW(BatchScheduler({}, BatchSchedulerOptions{}), InvalidArgument);
}

TEST(ImageList, TextFileAndFolder) {
  auto dir = test::ScratchDir();
  std::filesystem::create_directories(dir / "photos" / "sub");
  test::WriteSyntheticImage(dir / "photos" / "b.png", 20, 20, 1);
  test::WriteSyntheticImage(dir / "photos" / "sub" / "a.jpg", 20, 20, 2);
  { std::ofstream(dir / "photos" / "notes.txt") << "not an image"; }
  auto folder = LoadImageList((dir / "photos").string());
  ASSERT_EQ(folder.size(), 2u);
  EXPECT_NE(folder[0].find("b.png"), std::string::npos);  // sorted by path
  {
    std::ofstream list(dir / "list.txt");
    list << "# training photos\n\nphotos/sub/a.jpg\n  photos/b.png  \n";
  }
  auto listed = LoadImageList((dir / "list.txt").string());
  ASSERT_EQ(listed.size(), 2u);
  EXPECT_NE(listed[0].find("a.jpg"), std::string::npos);
  auto rooted = LoadImageList((dir / "list.txt").string(), dir.string());
  EXPECT_EQ(rooted.size(), 2u);
  {
    std::ofstream list(dir / "bad.txt");
    list << "photos/b.png\nphotos/missing.png\n";
  }
  try {
    LoadImageList((dir / "bad.txt").string());
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("missing.png"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LoadImageList((dir / "nothing.txt").string()), IoError);
}

}  // namespace
}  // namespace ness::training
