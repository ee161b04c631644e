// SPDX-License-Identifier: MIT
// `ness make-benchmark sfm`: option validation, determinism by seed, the written layout, and the
// ground truth checked geometrically: with no noise and no exposure change, the floor seen by two
// views is related by the plane-induced homography of their reference poses.
#include "ness/eval/sfm_benchmark.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ness/error.hpp"

#include "libness/src/eval/sfm/colmap_text.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

std::vector<cv::Mat> TestPhotos() {
  const std::string dir =
      test::SourceDir() + "/data/debian/root/usr/share/doc/opencv-doc/examples/data";
  std::vector<cv::Mat> photos;
  for (const char* f : {"graf1.png", "baboon.jpg", "fruits.jpg", "building.jpg"}) {
    cv::Mat img = cv::imread(dir + "/" + f, cv::IMREAD_COLOR);
    EXPECT_FALSE(img.empty()) << dir << "/" << f
                              << " missing: scripts/fetch_photos.sh --opencv-doc-only";
    if (!img.empty()) photos.push_back(img);
  }
  return photos;
}

SfmBenchmarkOptions Small() {
  SfmBenchmarkOptions o;
  o.num_views = 4;
  o.width = 160;
  o.height = 120;
  o.focal_px = 130;
  return o;
}

TEST(SfmBenchmark, OptionsAreValidated) {
  std::string error;
  EXPECT_TRUE(SfmBenchmarkOptions{}.Check(&error));
  SfmBenchmarkOptions o;
  o.num_views = 2;
  test::ExpectCheckFails(o, "num_views");
  o = {};
  o.lighting = 0.9;
  EXPECT_FALSE(o.Check(&error));
  o = {};
  o.width = 10;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_THROW(RenderSfmScene({}, SfmBenchmarkOptions{}, 0), InvalidArgument);
}

TEST(SfmBenchmark, SameSeedSameScenesOtherSeedOtherScenes) {
  const auto photos = TestPhotos();
  ASSERT_EQ(photos.size(), 4u);
  const SfmScene a = RenderSfmScene(photos, Small(), 1);
  const SfmScene b = RenderSfmScene(photos, Small(), 1);
  SfmBenchmarkOptions other = Small();
  other.seed = 2;
  const SfmScene c = RenderSfmScene(photos, other, 1);
  ASSERT_EQ(a.views.size(), 4u);
  EXPECT_EQ(a.path, "track");  // scene 1 of the orbit / track / zigzag cycle
  for (size_t i = 0; i < a.views.size(); ++i) {
    EXPECT_EQ(cv::norm(a.views[i].image, b.views[i].image, cv::NORM_INF), 0);
    EXPECT_EQ(a.views[i].R, b.views[i].R);
    EXPECT_GT(cv::norm(a.views[i].image, c.views[i].image, cv::NORM_L1), 0);
  }
}

// Plane z = 0 (the floor) maps view i to view j by H = K (R_ji - t_ji n^T / d) K^-1 in camera-i
// coordinates, n and d the floor's normal and distance there.
cv::Matx33d FloorHomography(const SfmScene& s, int i, int j) {
  const cv::Matx33d K(s.fx, 0, s.cx, 0, s.fy, s.cy, 0, 0, 1);
  const SfmView &a = s.views[i], &b = s.views[j];
  const cv::Matx33d R = b.R * a.R.t();
  const cv::Vec3d t = b.t - R * a.t;
  const cv::Vec3d n = a.R * cv::Vec3d(0, 0, 1);  // floor normal in camera i
  const double d = n.dot(a.t);                   // n . X_cam = d on the floor (X_world z = 0)
  return K * (R + (t * n.t()) * (1.0 / d)) * K.inv();
}

TEST(SfmBenchmark, FloorPixelsAgreeUnderThePlaneHomographyOfTheTruePoses) {
  const auto photos = TestPhotos();
  ASSERT_EQ(photos.size(), 4u);
  SfmBenchmarkOptions o = Small();
  o.width = 320;
  o.height = 240;
  o.focal_px = 260;
  o.noise_sigma = 0;
  o.lighting = 0;
  const SfmScene s = RenderSfmScene(photos, o, 0);
  // Floor pixels of view 0 (the bottom rows; the boxes stand further up) seen in view 1.
  const cv::Matx33d H = FloorHomography(s, 0, 1);
  // H acts on COLMAP pixel coordinates (first centre at 0.5); warpPerspective on OpenCV's
  // (first centre at 0): conjugate by T = [1 0 0.5; 0 1 0.5; 0 0 1].
  const cv::Matx33d T(1, 0, 0.5, 0, 1, 0.5, 0, 0, 1);
  auto floor_difference = [&](double extra_shift_px) {
    const cv::Matx33d S(1, 0, extra_shift_px, 0, 1, 0, 0, 0, 1);
    const cv::Mat M(S * T.inv() * H * T);
    cv::Mat warped, valid;
    cv::warpPerspective(s.views[1].image,
                        warped,
                        M,
                        s.views[0].image.size(),
                        cv::INTER_LINEAR | cv::WARP_INVERSE_MAP);
    cv::warpPerspective(cv::Mat(s.views[1].image.size(), CV_8U, cv::Scalar(255)),
                        valid,
                        M,
                        s.views[0].image.size(),
                        cv::INTER_NEAREST | cv::WARP_INVERSE_MAP);
    const cv::Rect floor(20, 200, 280, 36);
    cv::Mat diff, grey;
    cv::absdiff(warped(floor), s.views[0].image(floor), diff);
    cv::cvtColor(diff, grey, cv::COLOR_BGR2GRAY);
    cv::Mat mask;
    cv::erode(valid(floor), mask, cv::Mat());
    EXPECT_GT(cv::countNonZero(mask), floor.area() / 2) << "the floor must be seen by both views";
    return cv::mean(grey, mask)[0];
  };
  const double exact = floor_difference(0);
  const double shifted = floor_difference(1.0);
  // A pixel of pose error moves the textured floor by tens of levels; the true poses leave only
  // resampling differences.
  EXPECT_LT(exact, 5.0);
  EXPECT_GT(shifted, 2 * exact) << "a 1 px shift must be visible";
}

TEST(SfmBenchmark, WritesImagesAndAReadableReferenceModel) {
  const auto photos_src =
      test::SourceDir() + "/data/debian/root/usr/share/doc/opencv-doc/examples/data";
  const auto dir = test::ScratchDir();
  const auto photos = dir / "photos";
  std::filesystem::create_directories(photos);
  for (const char* f : {"graf1.png", "baboon.jpg", "fruits.jpg"})
    std::filesystem::copy_file(photos_src + "/" + f, photos / f);
  SfmBenchmarkOptions o = Small();
  o.num_scenes = 2;
  const auto names = MakeSfmBenchmark(photos.string(), (dir / "out").string(), o);
  ASSERT_EQ(names, (std::vector<std::string>{"scene_000", "scene_001"}));
  const sfm::TextModel m = sfm::ReadTextModel((dir / "out/scene_001/sparse").string());
  ASSERT_EQ(m.images.size(), 4u);
  ASSERT_EQ(m.cameras.size(), 1u);
  EXPECT_EQ(m.cameras.at(1).model, "PINHOLE");
  EXPECT_EQ(m.cameras.at(1).params, (std::vector<double>{130, 130, 80, 60}));
  for (const auto& [id, im] : m.images) {
    const cv::Mat img = cv::imread((dir / "out/scene_001/images" / im.name).string());
    EXPECT_EQ(img.cols, 160);
    EXPECT_EQ(img.rows, 120);
  }
  EXPECT_TRUE(std::filesystem::exists(dir / "out/benchmark.json"));
  EXPECT_THROW(MakeSfmBenchmark((dir / "nothing").string(), (dir / "o2").string(), o), IoError);
}

}  // namespace
}  // namespace ness
