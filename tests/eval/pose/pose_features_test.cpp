// SPDX-License-Identifier: MIT
// ExtractPoseFeatures with the shared HDF5 feature cache: a run on part of the images (as an
// interrupted run leaves the cache), then a rerun on all of them extracts only the rest and gives
// the same features and the same pose results as a run without cache; incomplete entries are
// recomputed; a cache of another method is refused naming the file.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ness/error.hpp"
#include "ness/eval/pose_eval.hpp"

#include "libness/src/io/hdf5_handle.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

// Textured images: blurred uniform noise, 8 bit.
std::vector<PoseImage> WriteImages(const fs::path& dir, int n, std::mt19937& rng) {
  std::vector<PoseImage> out;
  for (int i = 0; i < n; ++i) {
    cv::Mat img(120 + 7 * i, 160, CV_8U);
    std::uniform_int_distribution<int> u(0, 255);
    for (int k = 0; k < img.rows * img.cols; ++k) img.data[k] = static_cast<uchar>(u(rng));
    cv::GaussianBlur(img, img, cv::Size(0, 0), 1.5);
    const std::string name = "im" + std::to_string(i) + ".png";
    cv::imwrite((dir / name).string(), img);
    out.push_back({name, 0});
  }
  out.push_back({"im0.png", 1});  // the same file rotated: its own cache entry
  return out;
}

void ExpectSameFeatures(const Features& a, const Features& b) {
  ASSERT_EQ(a.points.size(), b.points.size());
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  for (size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_EQ(a.points[i], b.points[i]);
    EXPECT_EQ(a.scores[i], b.scores[i]);
  }
  ASSERT_EQ(a.descriptors.size(), b.descriptors.size());
  EXPECT_EQ(cv::norm(a.descriptors, b.descriptors, cv::NORM_INF), 0.0);
}

PoseFeatureOptions Options(const fs::path& dir) {
  PoseFeatureOptions o;
  o.features.detector = "sift";
  o.features.num_keypoints = 300;
  o.root = dir.string();
  o.num_threads = 2;
  return o;
}

TEST(PoseFeatureCache, PartialCacheResumesWithSameResults) {
  const fs::path dir = test::ScratchDir();
  auto rng = test::TestRng();
  const auto images = WriteImages(dir, 4, rng);
  PoseFeatureOptions o = Options(dir);
  const PoseFeatureSet reference = ExtractPoseFeatures(images, o);  // no cache
  EXPECT_EQ(reference.extracted, 5);
  EXPECT_EQ(reference.cache_hits, 0);
  ASSERT_GT(reference.features[0].points.size(), 20u);
  // The rotated entry differs from the unrotated one but lies in the same (unrotated) frame.
  EXPECT_NE(reference.features[4].points, reference.features[0].points);

  o.cache_path = (dir / "cache/sift.h5").string();
  const std::vector<PoseImage> first(images.begin(), images.begin() + 2);
  const PoseFeatureSet part = ExtractPoseFeatures(first, o);  // "interrupted" after 2 images
  EXPECT_EQ(part.extracted, 2);
  const PoseFeatureSet resumed = ExtractPoseFeatures(images, o);
  EXPECT_EQ(resumed.cache_hits, 2);
  EXPECT_EQ(resumed.extracted, 3);
  EXPECT_EQ(resumed.extract_seconds[0], 0.0);
  for (size_t i = 0; i < images.size(); ++i)
    ExpectSameFeatures(resumed.features[i], reference.features[i]);
  const PoseFeatureSet again = ExtractPoseFeatures(images, o);
  EXPECT_EQ(again.cache_hits, 5);
  EXPECT_EQ(again.extracted, 0);

  // Same pose results from cached and fresh features (a pair with a known, arbitrary pose).
  PosePair pair;
  pair.K0 = pair.K1 = cv::Matx33d(200, 0, 80, 0, 200, 60, 0, 0, 1);
  pair.T_0to1.t = cv::Vec3d(1, 0, 0);
  PoseEvalOptions pe;
  pe.match.ratio = 0.95;
  pe.fundamental.max_iterations = 2000;
  for (int k = 1; k < 4; ++k) {
    const PosePairResult a =
        EvaluatePosePair(reference.features[0], reference.features[k], pair, pe);
    const PosePairResult b = EvaluatePosePair(again.features[0], again.features[k], pair, pe);
    EXPECT_EQ(a.num_matches, b.num_matches);
    EXPECT_EQ(a.num_inliers, b.num_inliers);
    EXPECT_EQ(a.error.rotation_deg, b.error.rotation_deg);
    EXPECT_EQ(a.error.translation_deg, b.error.translation_deg);
  }
}

TEST(PoseFeatureCache, IncompleteEntryIsRecomputedAndSignatureChecked) {
  const fs::path dir = test::ScratchDir();
  auto rng = test::TestRng();
  const auto images = WriteImages(dir, 2, rng);
  PoseFeatureOptions o = Options(dir);
  o.cache_path = (dir / "c.h5").string();
  const PoseFeatureSet full = ExtractPoseFeatures(images, o);
  // Cut an entry down to its points, as a write interrupted midway would leave it.
  {
    const io::Hdf5Handle file(H5Fopen(o.cache_path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT));
    ASSERT_TRUE(file.valid());
    const hid_t f = file.get();
    const std::string group = "img:" + (dir / "im1.png").string();
    std::string name;
    for (char c : group) name += c == '/' ? '|' : c;
    ASSERT_GT(H5Lexists(f, name.c_str(), H5P_DEFAULT), 0) << name;
    const io::Hdf5Handle g(H5Gopen2(f, name.c_str(), H5P_DEFAULT));
    ASSERT_GE(H5Ldelete(g.get(), "descriptors", H5P_DEFAULT), 0);
  }
  const PoseFeatureSet rerun = ExtractPoseFeatures(images, o);
  EXPECT_EQ(rerun.cache_hits, 2);
  EXPECT_EQ(rerun.extracted, 1);
  ExpectSameFeatures(rerun.features[1], full.features[1]);
  // Another method on the same cache file: refused, naming the file.
  o.features.num_keypoints = 100;
  try {
    ExtractPoseFeatures(images, o);
    ADD_FAILURE() << "no IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("c.h5"), std::string::npos) << e.what();
  }
  // An unreadable image names the file.
  o.cache_path.clear();
  try {
    ExtractPoseFeatures({{"missing.png", 0}}, o);
    ADD_FAILURE() << "no IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.png"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ness
