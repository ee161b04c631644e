// SPDX-License-Identifier: MIT
// COLMAP text model I/O: a written model reads back identically (poses, cameras, point errors
// and track lengths), quaternions round-trip, and malformed files name the file and line.
#include "libness/src/eval/sfm/colmap_text.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/calib3d.hpp>

#include "ness/error.hpp"

#include "tests/test_util.hpp"

namespace ness::sfm {
namespace {

TEST(ColmapText, RoundTripsAModel) {
  auto rng = test::TestRng();
  std::uniform_real_distribution<double> u(-1, 1);
  TextModel m;
  m.cameras[1] = {1, "PINHOLE", 640, 480, {520, 521, 320, 240}};
  m.cameras[2] = {2, "SIMPLE_RADIAL", 800, 600, {700, 400, 300, 0.01}};
  for (uint32_t i = 1; i <= 5; ++i) {
    cv::Mat R;
    cv::Rodrigues(cv::Mat(cv::Vec3d(u(rng), u(rng), u(rng))), R);
    TextImage im;
    im.id = i * 3;
    RotationToQuaternion(cv::Matx33d(R), im.q);
    im.t = cv::Vec3d(u(rng), u(rng), u(rng));
    im.camera_id = 1 + i % 2;
    im.name = "sub dir/view_" + std::to_string(i) + ".png";
    EXPECT_LT(cv::norm(im.R() - cv::Matx33d(R)), 1e-12);
    m.images[im.id] = im;
  }
  m.points.push_back({7, cv::Vec3d(1, 2, 3), 0.25, 0});
  const auto dir = test::ScratchDir();
  WriteTextModel(dir.string(), m);
  const TextModel r = ReadTextModel(dir.string());
  ASSERT_EQ(r.cameras.size(), 2u);
  EXPECT_EQ(r.cameras.at(2).model, "SIMPLE_RADIAL");
  EXPECT_EQ(r.cameras.at(2).params, m.cameras.at(2).params);
  ASSERT_EQ(r.images.size(), 5u);
  for (const auto& [id, im] : m.images) {
    const TextImage& b = r.images.at(id);
    EXPECT_EQ(b.name, im.name);
    EXPECT_EQ(b.camera_id, im.camera_id);
    EXPECT_LT(cv::norm(b.R() - im.R()), 1e-12);
    EXPECT_LT(cv::norm(b.t - im.t), 1e-12);
  }
  ASSERT_EQ(r.points.size(), 1u);
  EXPECT_DOUBLE_EQ(r.points[0].error, 0.25);
}

TEST(ColmapText, CountsTracksAndObservations) {
  const auto dir = test::ScratchDir();
  test::WriteFile(dir / "cameras.txt", "# c\n1 SIMPLE_PINHOLE 100 80 90 50 40\n");
  test::WriteFile(dir / "images.txt",
                  "# i\n1 1 0 0 0 0 0 0 1 a.png\n10 20 5 30 40 -1\n2 1 0 0 0 1 0 0 1 b.png\n\n");
  test::WriteFile(dir / "points3D.txt",
                  "5 0 0 1 255 0 0 0.5 1 0 2 0\n6 0 1 1 0 0 0 1.5 1 1 2 1 1 2\n");
  const TextModel m = ReadTextModel(dir.string());
  ASSERT_EQ(m.images.size(), 2u);
  EXPECT_EQ(m.images.at(1).num_points2d, 2);
  EXPECT_EQ(m.images.at(2).num_points2d, 0);
  EXPECT_LT(cv::norm(m.images.at(2).Centre() - cv::Vec3d(-1, 0, 0)), 1e-12);
  ASSERT_EQ(m.points.size(), 2u);
  EXPECT_EQ(m.points[0].track_length, 2);
  EXPECT_EQ(m.points[1].track_length, 3);
}

TEST(ColmapText, MalformedFilesNameFileAndLine) {
  const auto dir = test::ScratchDir();
  auto expect_error =
      [&](const std::string& cameras, const std::string& images, const std::string& needle) {
        test::WriteFile(dir / "cameras.txt", cameras);
        test::WriteFile(dir / "images.txt", images);
        try {
          ReadTextModel(dir.string());
          ADD_FAILURE() << "no error for " << needle;
        } catch (const IoError& e) {
          EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
        }
      };
  const std::string good_cam = "1 PINHOLE 10 10 1 1 5 5\n";
  expect_error("1 PINHOLE 10 10 1 1 5\n", "", "cameras.txt' line 1: PINHOLE needs 4");
  expect_error("1 NOPE 10 10 1\n", "", "unknown camera model 'NOPE'");
  expect_error(good_cam, "1 1 0 0 0 0 0 0 2 a.png\n\n", "camera id 2 not in cameras.txt");
  expect_error(good_cam, "\n\n1 0 0 0 0 0 0 0 1 a.png\n\n", "images.txt' line 3: invalid pose");
  expect_error(good_cam, "1 1 0 0 0 0 0 0 1\n", "missing image name");
  std::filesystem::remove(dir / "images.txt");
  try {
    ReadTextModel(dir.string());
    ADD_FAILURE();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("images.txt"), std::string::npos);
  }
}

}  // namespace
}  // namespace ness::sfm
