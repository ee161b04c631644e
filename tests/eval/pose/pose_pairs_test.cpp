// SPDX-License-Identifier: MIT
// Pair-list parsing of every layout on small fixtures written here: SuperGlue pairs text,
// IMC-PT CSV + HDF5 calibration, MegaDepth CSV + NumPy-pickled .npy (real NumPy bytes), ScanNet
// CSV + pose/intrinsic txt; malformed lists and calibration files name the file and the line.
#include "ness/eval/pose_pairs.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "ness/error.hpp"
#include "ness/eval/pose_eval.hpp"

#include "libness/src/eval/pose/calibration_io.hpp"
#include "tests/eval/pose/synthetic_scene.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

// A MegaDepth calibration file as written by real NumPy (np.save of {'extrinsics': 4x4,
// 'intrinsics': 3x3}, allow_pickle) from tests/eval/pose/data/ (see its README.md).
std::string NumpyCalibration(const std::string& name) {
  const std::string bytes =
      test::ReadFile(fs::path(test::SourceDir()) / "tests/eval/pose/data" / (name + ".npy"));
  EXPECT_FALSE(bytes.empty()) << name;
  return bytes;
}

void WriteH5(const fs::path& p,
             const std::vector<std::pair<std::string, std::vector<double>>>& sets) {
  std::vector<pose_internal::H5Dataset> datasets;
  for (const auto& [name, v] : sets) {
    datasets.push_back(
        {name, v.size() == 3 ? std::vector<size_t>{3} : std::vector<size_t>{3, 3}, v});
  }
  pose_internal::WriteH5Doubles(p.string(), datasets);
}

void ExpectNear(const cv::Matx33d& a, const cv::Matx33d& b, double tol) {
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(a.val[i], b.val[i], tol) << "element " << i;
}

TEST(PosePairsText, ParsesRowMajorMatricesAndSkipsComments) {
  const fs::path dir = test::ScratchDir();
  const std::string text =
      "# comment\n\n"
      "a/0.jpg b/1.jpg 0 1 500 0 320 0 501 240 0 0 1  600 0 330 0 601 250 0 0 1  "
      "0 -1 0 0.1  1 0 0 0.2  0 0 1 0.3  0 0 0 1\n";
  test::WriteFile(dir / "pairs.txt", text);
  const auto pairs = LoadPosePairs((dir / "pairs.txt").string());
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(DetectPoseLayout((dir / "pairs.txt").string()), PoseLayout::kPairsText);
  const PosePair& p = pairs[0];
  EXPECT_EQ(p.image0, "a/0.jpg");
  EXPECT_EQ(p.image1, "b/1.jpg");
  EXPECT_EQ(p.rot0, 0);
  EXPECT_EQ(p.rot1, 1);
  ExpectNear(p.K0, cv::Matx33d(500, 0, 320, 0, 501, 240, 0, 0, 1), 0);
  ExpectNear(p.K1, cv::Matx33d(600, 0, 330, 0, 601, 250, 0, 0, 1), 0);
  ExpectNear(p.T_0to1.R, cv::Matx33d(0, -1, 0, 1, 0, 0, 0, 0, 1), 0);
  EXPECT_EQ(p.T_0to1.t, cv::Vec3d(0.1, 0.2, 0.3));
}

TEST(PosePairsText, WriteReadRoundTrip) {
  const fs::path dir = test::ScratchDir();
  std::mt19937 rng = test::TestRng();
  std::vector<PosePair> pairs(3);
  for (auto& p : pairs) {
    p.image0 = "x" + std::to_string(rng() % 100) + ".png";
    p.image1 = "y.png";
    p.K0 = cv::Matx33d(512.25, 0, 319.5, 0, 513.125, 239.5, 0, 0, 1);
    p.T_0to1.R = test::RotationFromAxisAngle({1, 2, 3}, 0.3);
    p.T_0to1.t = {0.1 * (rng() % 10), -0.7, 1.0 / 3.0};
  }
  WritePosePairsText((dir / "p.txt").string(), pairs);
  const auto back = LoadPosePairs((dir / "p.txt").string());
  ASSERT_EQ(back.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(back[i].image0, pairs[i].image0);
    ExpectNear(back[i].K0, pairs[i].K0, 0);
    ExpectNear(back[i].T_0to1.R, pairs[i].T_0to1.R, 0);
    EXPECT_EQ(back[i].T_0to1.t, pairs[i].T_0to1.t);
  }
}

TEST(PosePairsText, MalformedLinesNameFileAndLine) {
  const fs::path dir = test::ScratchDir();
  const std::string good =
      "a b 0 0 1 0 0 0 1 0 0 0 1 1 0 0 0 1 0 0 0 1 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n";
  test::WriteFile(dir / "short.txt", good + "\na b 0 0 1 0 0\n");
  test::ExpectIoErrorWith([&] { LoadPosePairs((dir / "short.txt").string()); },
                          {"short.txt:3", "38 fields"});
  std::string bad = good;
  bad.replace(bad.find(" 0 1 0 0 0 1 1"), 4, " x 1");
  test::WriteFile(dir / "nan.txt", bad);
  test::ExpectIoErrorWith([&] { LoadPosePairs((dir / "nan.txt").string()); }, {"nan.txt:1", "'x'"});
  test::WriteFile(dir / "singular.txt",
                  "a b 0 0 0 0 0 0 0 0 0 0 0 1 0 0 0 1 0 0 0 1 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n");
  test::ExpectIoErrorWith([&] { LoadPosePairs((dir / "singular.txt").string()); },
                          {"singular.txt:1", "singular"});
  test::ExpectIoErrorWith([&] { LoadPosePairs((dir / "missing.txt").string()); }, {"missing.txt"});
}

// World->camera extrinsics of two cameras, and the expected relative pose.
struct TwoCameras {
  cv::Matx33d R0 = test::RotationFromAxisAngle({0, 1, 0.2}, 0.15);
  cv::Vec3d t0{0.3, -0.2, 1.0};
  cv::Matx33d R1 = test::RotationFromAxisAngle({1, 0, 0.3}, -0.25);
  cv::Vec3d t1{-0.5, 0.1, 0.4};
};

std::vector<double> Flat(const cv::Matx33d& m) { return std::vector<double>(m.val, m.val + 9); }

// The pair's relative pose is camera 1 relative to camera 0 of `c`, to `tol`.
void ExpectRelativePose(const PosePair& pair, const TwoCameras& c, double tol) {
  ExpectNear(pair.T_0to1.R, c.R1 * c.R0.t(), tol);
  const cv::Vec3d t = c.t1 - c.R1 * c.R0.t() * c.t0;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(pair.T_0to1.t[i], t[i], tol);
}

TEST(PosePairsCsv, ImcPtWithHdf5Calibration) {
  const fs::path dir = test::ScratchDir();
  TwoCameras c;
  const cv::Matx33d K0(700, 0, 400, 0, 702, 300, 0, 0, 1), K1(650, 0, 380, 0, 651, 290, 0, 0, 1);
  WriteH5(dir / "scene/dense/calibration/a.h5",
          {{"R", Flat(c.R0)}, {"T", {c.t0[0], c.t0[1], c.t0[2]}}, {"K", Flat(K0)}});
  WriteH5(dir / "scene/dense/calibration/b.h5",
          {{"R", Flat(c.R1)}, {"T", {c.t1[0], c.t1[1], c.t1[2]}}, {"K", Flat(K1)}});
  test::WriteFile(dir / "test_pairs.csv",
                  ",scene_name,image1,image2,depth1,depth2,calib1,calib2\n"
                  "0,scene,scene/dense/images/a.jpg,scene/dense/images/b.jpg,d1.h5,d2.h5,"
                  "scene/dense/calibration/a.h5,scene/dense/calibration/b.h5\n");
  const std::string list = (dir / "test_pairs.csv").string();
  EXPECT_EQ(DetectPoseLayout(list), PoseLayout::kImcPt);
  const auto pairs = LoadPosePairs(list);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].scene, "scene");
  EXPECT_EQ(pairs[0].image0, "scene/dense/images/a.jpg");
  ExpectNear(pairs[0].K0, K0, 1e-12);
  ExpectNear(pairs[0].K1, K1, 1e-12);
  ExpectRelativePose(pairs[0], c, 1e-12);
  // A calibration file without K: the error names the list line and the h5 file.
  WriteH5(dir / "scene/dense/calibration/b.h5", {{"R", Flat(c.R1)}, {"T", {1, 2, 3}}});
  test::ExpectIoErrorWith([&] { LoadPosePairs(list); }, {"test_pairs.csv:2", "b.h5", "'K'"});
  // A row with a missing field.
  test::WriteFile(dir / "bad.csv",
                  ",scene_name,image1,image2,depth1,depth2,calib1,calib2\n0,s,a,b,c,d,e.h5\n");
  test::ExpectIoErrorWith(
      [&] { LoadPosePairs((dir / "bad.csv").string(), "", PoseLayout::kImcPt); },
      {"bad.csv:2", "fields"});
  test::WriteFile(dir / "nohdr.csv", ",scene_name,image1,image2,calib2\n");
  test::ExpectIoErrorWith(
      [&] { LoadPosePairs((dir / "nohdr.csv").string(), "", PoseLayout::kImcPt); },
      {"nohdr.csv:1", "calib1"});
}

TEST(PosePairsCsv, MegaDepthWithNumpyPickledCalibration) {
  const fs::path root = test::ScratchDir();
  test::WriteFile(root / "Undistorted_SfM/0015/data/a.npy", NumpyCalibration("megadepth_calib0"));
  test::WriteFile(root / "Undistorted_SfM/0015/data/b.npy", NumpyCalibration("megadepth_calib1"));
  test::WriteFile(root / "Undistorted_SfM/0015/data/c.npy",
                  NumpyCalibration("megadepth_calib0_protocol2"));
  test::WriteFile(
      root / "SceneInfo/test_pairs.csv",
      ",scene_name,image1,image2,depth1,depth2,calib1,calib2\n"
      "0,0015,Undistorted_SfM/0015/images/a.jpg,Undistorted_SfM/0015/images/b.jpg,x.h5,y.h5,"
      "Undistorted_SfM/0015/data/a.npy,Undistorted_SfM/0015/data/b.npy\n"
      "1,0015,c.jpg,b.jpg,x.h5,y.h5,Undistorted_SfM/0015/data/c.npy,Undistorted_SfM/0015/"
      "data/b.npy\n");
  const std::string list = (root / "SceneInfo/test_pairs.csv").string();
  EXPECT_EQ(DetectPoseLayout(list), PoseLayout::kMegaDepth);
  const auto pairs = LoadPosePairs(list, root.string());
  ASSERT_EQ(pairs.size(), 2u);
  const cv::Matx33d R0 = test::RotationFromAxisAngle({0, 1, 0}, 0.1);
  const cv::Matx33d R1 = test::RotationFromAxisAngle({1, 0.2, 0}, -0.2);
  const cv::Vec3d t0(0.5, -1, 2), t1(1.5, 0.2, -0.3);
  for (const auto& p : pairs) {
    ExpectNear(p.K0, cv::Matx33d(500, 0, 320, 0, 503, 240, 0, 0, 1), 0);
    ExpectNear(p.K1, cv::Matx33d(610.5, 0, 320, 0, 613.5, 240, 0, 0, 1), 0);  // float32 exact
    ExpectNear(p.T_0to1.R, R1 * R0.t(), 1e-12);
    const cv::Vec3d t = t1 - R1 * R0.t() * t0;
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(p.T_0to1.t[i], t[i], 1e-12);
  }
  // A truncated pickle names the calibration file and the list line.
  const std::string calib1 = NumpyCalibration("megadepth_calib1");
  test::WriteFile(root / "Undistorted_SfM/0015/data/b.npy", calib1.substr(0, calib1.size() - 100));
  test::ExpectIoErrorWith([&] { LoadPosePairs(list, root.string()); },
                          {"test_pairs.csv:2", "b.npy"});
}

TEST(PosePairsCsv, ScanNetPosesAreCameraToWorld) {
  const fs::path root = test::ScratchDir();
  TwoCameras c;
  auto pose_text = [](const cv::Matx33d& R, const cv::Vec3d& t) {
    // camera->world = inverse of world->camera [R | t].
    const cv::Matx33d Rt = R.t();
    const cv::Vec3d C = -(Rt * t);
    std::ostringstream s;
    s.precision(17);
    for (int r = 0; r < 3; ++r)
      s << Rt(r, 0) << " " << Rt(r, 1) << " " << Rt(r, 2) << " " << C[r] << "\n";
    s << "0 0 0 1\n";
    return s.str();
  };
  test::WriteFile(root / "scans_test/scene0707_00/pose/0.txt", pose_text(c.R0, c.t0));
  test::WriteFile(root / "scans_test/scene0707_00/pose/10.txt", pose_text(c.R1, c.t1));
  test::WriteFile(root / "scans_test/scene0707_00/intrinsic/intrinsic_color.txt",
                  "1170.1 0 647.7 0\n0 1170.2 483.7 0\n0 0 1 0\n0 0 0 1\n");
  test::WriteFile(
      root / "test_pairs.csv",
      ",scene_name,frame_interval,image1,image2,depth1,depth2,calib1,calib2\n"
      "0,scene0707_00,10,scans_test/scene0707_00/color/0.jpg,scans_test/scene0707_00/color/10.jpg,"
      "d0.png,d10.png,scans_test/scene0707_00/pose/0.txt,scans_test/scene0707_00/pose/10.txt\n");
  const std::string list = (root / "test_pairs.csv").string();
  EXPECT_EQ(DetectPoseLayout(list), PoseLayout::kScanNet);
  const auto pairs = LoadPosePairs(list);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].category, "10");
  ExpectNear(pairs[0].K0, cv::Matx33d(1170.1, 0, 647.7, 0, 1170.2, 483.7, 0, 0, 1), 1e-12);
  ExpectRelativePose(pairs[0], c, 1e-9);
  // A pose file with a bad number names the file and its line.
  test::WriteFile(root / "scans_test/scene0707_00/pose/10.txt",
                  "1 0 0 0\n0 1 0 0\n0 0 one 0\n0 0 0 1\n");
  test::ExpectIoErrorWith([&] { LoadPosePairs(list); }, {"test_pairs.csv:2", "10.txt:3", "'one'"});
  test::WriteFile(root / "scans_test/scene0707_00/pose/10.txt",
                  "-inf -inf -inf -inf\n-inf -inf -inf -inf\n-inf -inf -inf -inf\n0 0 0 1\n");
  test::ExpectIoErrorWith([&] { LoadPosePairs(list); }, {"10.txt", "not finite"});
}

TEST(PoseLayoutNames, RoundTrip) {
  for (PoseLayout l : {PoseLayout::kAuto,
                       PoseLayout::kPairsText,
                       PoseLayout::kImcPt,
                       PoseLayout::kMegaDepth,
                       PoseLayout::kScanNet}) {
    EXPECT_EQ(ParsePoseLayout(ToString(l)), l);
  }
  EXPECT_THROW(ParsePoseLayout("hpatches"), InvalidArgument);
}

TEST(UnrotatePoint, InvertsCvRotate) {
  const int w = 7, h = 5;
  for (int k = 0; k < 4; ++k) {
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        cv::Mat img(h, w, CV_8U, cv::Scalar(0));
        img.at<uchar>(y, x) = 255;
        for (int i = 0; i < k; ++i) cv::rotate(img, img, cv::ROTATE_90_COUNTERCLOCKWISE);
        cv::Point loc;
        cv::minMaxLoc(img, nullptr, nullptr, nullptr, &loc);
        const cv::Point2f back = UnrotatePoint(cv::Point2f(loc), k, w, h);
        EXPECT_EQ(back, cv::Point2f(x, y)) << "k " << k;
      }
    }
  }
}

}  // namespace
}  // namespace ness
