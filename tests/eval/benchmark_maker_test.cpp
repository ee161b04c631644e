// SPDX-License-Identifier: MIT
// make-benchmark homography: byte-identical output for the same seed, different for another
// seed, ground truth consistent with the rendered images, and an end-to-end evaluation on it
// (SIFT + RootSIFT; with the HDF5 feature cache and its resume).
#include "ness/eval/benchmark_maker.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "ness/error.hpp"
#include "ness/eval/homography_eval.hpp"
#include "ness/eval/hpatches.hpp"

#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

// Synthetic "photos": smooth random blobs plus edges, enough texture for SIFT.
void WritePhotos(const fs::path& dir, int n, std::mt19937& rng) {
  fs::create_directories(dir);
  for (int k = 0; k < n; ++k) {
    cv::Mat img(360, 480, CV_8UC3);
    cv::randu(img, 0, 255);
    cv::GaussianBlur(img, img, cv::Size(0, 0), 2.0);
    for (int i = 0; i < 60; ++i) {
      cv::Point c(rng() % 480, rng() % 360);
      cv::circle(img, c, 4 + rng() % 20, cv::Scalar(rng() % 255, rng() % 255, rng() % 255), -1);
      cv::rectangle(img,
                    c,
                    c + cv::Point(10 + rng() % 30, 10 + rng() % 30),
                    cv::Scalar(rng() % 255, rng() % 255, rng() % 255),
                    2);
    }
    cv::imwrite((dir / ("photo" + std::to_string(k) + ".png")).string(), img);
  }
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

HomographyBenchmarkOptions Small(uint32_t seed) {
  HomographyBenchmarkOptions o;
  o.width = 320;
  o.height = 240;
  o.seed = seed;
  return o;
}

TEST(MakeHomographyBenchmark, DeterministicBySeed) {
  auto rng = test::TestRng();
  const auto dir = test::ScratchDir();
  WritePhotos(dir / "photos", 2, rng);
  const auto a = MakeHomographyBenchmark((dir / "photos").string(), (dir / "a").string(), Small(7));
  MakeHomographyBenchmark((dir / "photos").string(), (dir / "b").string(), Small(7));
  MakeHomographyBenchmark((dir / "photos").string(), (dir / "c").string(), Small(8));
  ASSERT_EQ(a.sequences.size(), 2u);
  EXPECT_EQ(a.sequences[0], "v_photo0");
  EXPECT_EQ(a.sequences[1], "i_photo1");
  EXPECT_EQ(a.num_pairs, 10);
  for (const auto& seq : a.sequences) {
    for (const std::string f : {"1.ppm", "4.ppm", "6.ppm", "H_1_2", "H_1_6"}) {
      EXPECT_EQ(Slurp(dir / "a" / seq / f), Slurp(dir / "b" / seq / f)) << seq << "/" << f;
    }
    EXPECT_NE(Slurp(dir / "a" / seq / "H_1_6"), Slurp(dir / "c" / seq / "H_1_6")) << seq;
  }
  EXPECT_EQ(ReadHomographyPairList((dir / "a" / "pairs.csv").string(), (dir / "a").string()).size(),
            10u);
}

TEST(MakeHomographyBenchmark, GroundTruthMatchesTheImages) {
  auto rng = test::TestRng();
  const auto dir = test::ScratchDir();
  WritePhotos(dir / "photos", 1, rng);
  MakeHomographyBenchmark((dir / "photos").string(), (dir / "out").string(), Small(3));
  const fs::path seq = dir / "out" / "v_photo0";
  cv::Mat i1 = cv::imread((seq / "1.ppm").string(), cv::IMREAD_GRAYSCALE);
  for (int j = 2; j <= 6; ++j) {
    cv::Mat ij = cv::imread((seq / (std::to_string(j) + ".ppm")).string(), cv::IMREAD_GRAYSCALE);
    const cv::Matx33d h = ReadHomographyFile((seq / ("H_1_" + std::to_string(j))).string());
    // Warp image 1 by H and compare with image j where image 1 covers it (away from edges).
    cv::Mat warped, mask;
    cv::warpPerspective(i1, warped, cv::Mat(h), ij.size());
    cv::warpPerspective(cv::Mat(i1.size(), CV_8U, cv::Scalar(255)), mask, cv::Mat(h), ij.size());
    cv::erode(mask, mask, cv::Mat(), cv::Point(-1, -1), 3);
    ASSERT_GT(cv::countNonZero(mask), 1000);
    cv::Mat diff;
    cv::absdiff(warped, ij, diff);
    const double mean_err = cv::mean(diff, mask)[0];
    // A wrong homography (for example the identity) gives tens of grey levels here.
    EXPECT_LT(mean_err, 8.0) << "pair 1->" << j;
    cv::absdiff(i1, ij, diff);
    if (j >= 4) {
      EXPECT_GT(cv::mean(diff, mask)[0], 15.0) << "pair 1->" << j << " barely moved";
    }
  }
}

TEST(MakeHomographyBenchmark, BadInputs) {
  const auto dir = test::ScratchDir();
  EXPECT_THROW(MakeHomographyBenchmark((dir / "none").string(), (dir / "o").string(), Small(0)),
               IoError);
  fs::create_directories(dir / "empty");
  EXPECT_THROW(MakeHomographyBenchmark((dir / "empty").string(), (dir / "o").string(), Small(0)),
               InvalidArgument);
  std::ofstream(dir / "empty" / "broken.png") << "not a png";
  EXPECT_THROW(MakeHomographyBenchmark((dir / "empty").string(), (dir / "o").string(), Small(0)),
               IoError);
  auto o = Small(0);
  o.width = 8;
  std::string e;
  EXPECT_FALSE(o.Check(&e));
}

// The pairs of a synthetic benchmark made in dir / "hp" from `num_photos` photos written to
// dir / "photos" (the test's seed), with Small(seed).
std::vector<HomographyPair> SyntheticPairs(const fs::path& dir, int num_photos, uint32_t seed) {
  auto rng = test::TestRng();
  WritePhotos(dir / "photos", num_photos, rng);
  MakeHomographyBenchmark((dir / "photos").string(), (dir / "hp").string(), Small(seed));
  return ScanHPatchesFolder((dir / "hp").string());
}

TEST(EvaluateHomography, EndToEndOnASyntheticBenchmarkWithCacheResume) {
  const auto dir = test::ScratchDir();
  const auto pairs = SyntheticPairs(dir, 2, 11);
  ASSERT_EQ(pairs.size(), 10u);
  HomographyEvalOptions o;
  o.features.detector = "sift";
  o.features.num_keypoints = 500;
  o.ransac.threshold = 3.0;
  o.num_threads = 2;
  o.cache_path = (dir / "cache.h5").string();
  const EvalResult r = EvaluateHomography(pairs, o);
  EXPECT_EQ(r.num_pairs, 10);
  EXPECT_EQ(r.protocol, "homography");
  EXPECT_EQ(r.method, "sift+rootsift");
  ASSERT_TRUE(r.summaries.count("h_maa"));
  for (const char* s : {"all", "illumination", "viewpoint"})
    ASSERT_TRUE(r.summaries.at("h_maa").count(s));
  // Exact ground truth and textured images: SIFT must do well (a broken pipeline gives ~0).
  EXPECT_GT(r.summaries.at("h_maa").at("all"), 0.5);
  EXPECT_GT(r.curves.at("mma").values.at("all")[2], 0.5);
  EXPECT_GT(r.curves.at("repeatability").values.at("all")[2], 0.3);
  // Localisation error: a mean over correctly re-detected points (<= 3 px), finite on textured
  // pairs, every pair contributing.
  EXPECT_GT(r.summaries.at("localization_error").at("all"), 0.0);
  EXPECT_LT(r.summaries.at("localization_error").at("all"), 3.0);
  EXPECT_EQ(r.summaries.at("localization_error_excluded").at("all"), 0);
  EXPECT_EQ(r.numeric_parameters.at("localization_threshold_px"), 3.0);
  EXPECT_EQ(r.curves.at("mma").thresholds.size(), 10u);
  EXPECT_EQ(r.curves.at("h_acc").thresholds.size(), 5u);
  EXPECT_EQ(r.numeric_parameters.at("feature_cache_hits"), 0);
  // Second run: every image from the cache, identical metrics; another thread count too.
  o.num_threads = 1;
  const EvalResult again = EvaluateHomography(pairs, o);
  EXPECT_EQ(again.numeric_parameters.at("feature_cache_hits"), 12);
  EXPECT_EQ(again.summaries.at("h_maa"), r.summaries.at("h_maa"));
  EXPECT_EQ(again.curves.at("mma").values, r.curves.at("mma").values);
  // A cache of another method is refused, naming the file.
  o.features.num_keypoints = 100;
  try {
    EvaluateHomography(pairs, o);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("cache.h5"), std::string::npos);
  }
}

TEST(EvaluateHomography, UnreadablePairCountsAsFailureNotDropped) {
  const auto dir = test::ScratchDir();
  auto pairs = SyntheticPairs(dir, 1, 5);
  // A flat image 2: no keypoints, no matches: the estimate fails; the pair still counts.
  cv::imwrite(pairs[4].image2, cv::Mat(240, 320, CV_8UC3, cv::Scalar(128, 128, 128)));
  HomographyEvalOptions o;
  o.features.detector = "sift";
  o.features.num_keypoints = 300;
  const EvalResult r = EvaluateHomography(pairs, o);
  EXPECT_EQ(r.num_pairs, 5);
  EXPECT_GE(r.num_failures, 1);
  EXPECT_LE(r.curves.at("h_acc").values.at("all")[4], 0.8 + 1e-12);
  // The flat pair has no correctly re-detected keypoint: out of the LE mean, and counted.
  EXPECT_EQ(r.summaries.at("localization_error_excluded").at("all"), 1);
  EXPECT_TRUE(std::isfinite(r.summaries.at("localization_error").at("all")));
  // A missing image is an input error naming the file, not a silent failure.
  fs::remove(pairs[0].image1);
  try {
    EvaluateHomography(pairs, o);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("1.ppm"), std::string::npos) << e.what();
  }
}

TEST(TuneHomography, PicksArgmaxOfTheGrids) {
  const auto dir = test::ScratchDir();
  const auto pairs = SyntheticPairs(dir, 1, 2);
  HomographyEvalOptions o;
  o.features.detector = "sift";
  o.features.num_keypoints = 300;
  TuningTrace t;
  const auto tuned = TuneHomography(pairs, o, {0.5, 0.9, 1.0}, {0.5, 3.0}, &t);
  ASSERT_EQ(t.ratio_maa.size(), 3u);
  ASSERT_EQ(t.threshold_maa.size(), 2u);
  const double best_ratio_maa = *std::max_element(t.ratio_maa.begin(), t.ratio_maa.end());
  EXPECT_EQ(
      tuned.ratio,
      t.ratio_grid[std::max_element(t.ratio_maa.begin(), t.ratio_maa.end()) - t.ratio_maa.begin()]);
  EXPECT_GT(best_ratio_maa, 0.0);
  EXPECT_EQ(t.best_maa, *std::max_element(t.threshold_maa.begin(), t.threshold_maa.end()));
  EXPECT_EQ(tuned.ransac.threshold, t.best_threshold);
  EXPECT_GT(t.best_maa, 0.3);
}

}  // namespace
}  // namespace ness
