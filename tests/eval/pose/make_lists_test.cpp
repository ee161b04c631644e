// SPDX-License-Identifier: MIT
// `ness make-lists` on small fixtures in each dataset layout: NumPy / h5py parts written by
// make_list_fixtures.py (Debian python3-numpy, python3-h5py), COLMAP models, calibration HDF5 and
// ScanNet pose folders written here. Checks the documented rules, determinism by seed, that
// `ness eval pose`'s loader reads the output, and that errors name the file.
#include "ness/eval/make_lists.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "ness/error.hpp"
#include "ness/eval/pose_pairs.hpp"

#include "libness/src/eval/pose/calibration_io.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

// Runs make_list_fixtures.py once per test into a scratch folder.
fs::path Fixtures() {
  const fs::path dir = test::ScratchDir();
  const char* py = std::getenv("NESS_TEST_PYTHON");
  const std::string cmd =
      std::string(py ? py : "/usr/bin/python3") + " " +
      (fs::path(test::SourceDir()) / "tests/eval/pose/make_list_fixtures.py").string() + " " +
      dir.string() + " > /dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << "fixture script failed (needs python3-numpy, h5py)";
  return dir;
}

std::set<std::pair<std::string, std::string>> ReadPairsText(const fs::path& p) {
  std::set<std::pair<std::string, std::string>> out;
  std::ifstream in(p);
  std::string a, b;
  while (in >> a >> b) out.emplace(a, b);
  return out;
}

// column index by header name
size_t Col(const PairList& l, const std::string& name) {
  for (size_t i = 1; i < l.header.size(); ++i)
    if (l.header[i] == name) return i - 1;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

// ---------------------------------------------------------------- MegaDepth

// `ness make-lists megadepth` on the fixture copy in fx / "megadepth", one scene.
MakeListsOptions MegaDepthOptions(const fs::path& fx, const std::string& scene) {
  MakeListsOptions o;
  o.dataset = "megadepth";
  o.root = (fx / "megadepth").string();
  o.scenes = {scene};
  return o;
}

TEST(MakeListsMegaDepth, OverlapRuleObjectArraysAndCalibration) {
  const fs::path fx = Fixtures();
  MakeListsOptions o = MegaDepthOptions(fx, "0015");
  o.samples = 1000;  // more than the candidates: all of them
  const PairList l = MakePairList(o);
  std::set<std::pair<std::string, std::string>> got;
  for (const auto& r : l.rows) got.emplace(r[Col(l, "image1")], r[Col(l, "image2")]);
  EXPECT_EQ(got.size(), l.rows.size()) << "duplicate pairs";
  EXPECT_EQ(got, ReadPairsText(fx / "megadepth/expected_0015.txt"));  // numpy's np.where
  // Boundaries (0.5 and 1.0 in; 0.4999, 1.0001 and the unposed image 3 out) are in the fixture.
  EXPECT_TRUE(got.count(
      {"Undistorted_SfM/0015/images/img00.jpg", "Undistorted_SfM/0015/images/img01.jpg"}));
  EXPECT_FALSE(got.count(
      {"Undistorted_SfM/0015/images/img01.jpg", "Undistorted_SfM/0015/images/img02.jpg"}));
  EXPECT_EQ(l.rows[0][Col(l, "depth1")],
            "phoenix/S6/zl548/MegaDepth_v1/0015/dense0/depths/img00.h5");
  EXPECT_EQ(l.rows[0][Col(l, "calib1")], "Undistorted_SfM/0015/data/img00.npz");
  EXPECT_EQ(l.calibration_files_written, 7);  // every posed image takes part in some pair
  // The list goes through `ness eval pose`'s loader with the written .npz calibration.
  const std::string csv = (fx / "megadepth/SceneInfo/test_pairs.csv").string();
  WritePairListCsv(csv, l);
  EXPECT_EQ(DetectPoseLayout(csv), PoseLayout::kMegaDepth);
  const auto pairs = LoadPosePairs(csv, o.root);
  ASSERT_EQ(pairs.size(), l.rows.size());
  // img00 -> img01: K0 = diag(500, 501), poses R_i = rot([0.1 i, 1, 0.2], 0.05 i), t_i.
  auto rot = [](Eigen::Vector3d axis, double angle) {
    return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  };
  const Eigen::Matrix3d R0 = Eigen::Matrix3d::Identity(), R1 = rot({0.1, 1, 0.2}, 0.05);
  const Eigen::Vector3d t0(0, -0.2, 1.0), t1(0.1, -0.2, 1.01);
  const Eigen::Matrix3d R = R1 * R0.transpose();
  const Eigen::Vector3d t = t1 - R * t0;
  EXPECT_DOUBLE_EQ(pairs[0].K0(0, 0), 500.0);
  EXPECT_DOUBLE_EQ(pairs[0].K1(1, 1), 502.0);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(pairs[0].T_0to1.t[i], t[i], 1e-12);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(pairs[0].T_0to1.R(i, j), R(i, j), 1e-12);
  }
}

TEST(MakeListsMegaDepth, SamplesArePinnedBySeed) {
  const fs::path fx = Fixtures();
  // Numeric (n, 3, 3) arrays and '<U' paths, np.savez (stored).
  MakeListsOptions o = MegaDepthOptions(fx, "0022");
  const PairList a = MakePairList(o), b = MakePairList(o);
  ASSERT_EQ(a.rows.size(), 200u);  // 425 candidates, 200 a scene
  EXPECT_EQ(a.rows, b.rows);
  const auto expected = ReadPairsText(fx / "megadepth/expected_0022.txt");
  std::set<std::pair<std::string, std::string>> got;
  for (const auto& r : a.rows) {
    got.emplace(r[1], r[2]);
    EXPECT_TRUE(expected.count({r[1], r[2]})) << r[1] << " " << r[2];
  }
  EXPECT_EQ(got.size(), 200u);
  o.seed = 7;
  const PairList c = MakePairList(o);
  EXPECT_EQ(c.rows.size(), 200u);
  EXPECT_NE(c.rows, a.rows);
  // The CSV bytes are the same for the same seed (what two users compare).
  WritePairListCsv((fx / "a.csv").string(), a);
  WritePairListCsv((fx / "b.csv").string(), b);
  EXPECT_EQ(test::ReadFile(fx / "a.csv"), test::ReadFile(fx / "b.csv"));
}

TEST(MakeListsMegaDepth, ErrorsNameTheFile) {
  const fs::path fx = Fixtures();
  MakeListsOptions o = MegaDepthOptions(fx, "0099");
  test::ExpectIoErrorWith([&] { MakePairList(o); }, {"0099.npz"});
  const fs::path info = fx / "megadepth/scene_info/0015.npz";
  std::string bytes = test::ReadFile(info);
  bytes[bytes.size() / 3] ^= 0x5a;  // inside deflated data: zlib or CRC error
  test::WriteFile(info, bytes);
  o.scenes = {"0015"};
  test::ExpectIoErrorWith([&] { MakePairList(o); }, {"0015.npz"});
  test::WriteFile(info, "not a zip");
  test::ExpectIoErrorWith([&] { MakePairList(o); }, {"0015.npz", "not a .npz"});
  std::string error;
  o.split = "val";
  EXPECT_FALSE(o.Check(&error));
}

// ---------------------------------------------------------------- ScanNet

std::string PoseText(double tx) {
  std::ostringstream s;
  s << "1 0 0 " << tx << "\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  return s.str();
}

// 400 frames 0..399; frame 57 has an invalid (-inf) pose, frame 150 was not exported.
fs::path ScanNetFixture(const std::string& scans, const std::string& scene) {
  const fs::path root = test::ScratchDir();
  for (int n = 0; n < 400; ++n) {
    if (n == 150) continue;
    const std::string text = n == 57 ? "-inf -inf -inf -inf\n-inf -inf -inf -inf\n"
                                       "-inf -inf -inf -inf\n0 0 0 1\n"
                                     : PoseText(0.01 * n);
    test::WriteFile(root / scans / scene / "pose" / (std::to_string(n) + ".txt"), text);
  }
  test::WriteFile(root / scans / scene / "intrinsic/intrinsic_color.txt",
                  "1170 0 640 0\n0 1170 480 0\n0 0 1 0\n0 0 0 1\n");
  return root;
}

TEST(MakeListsScanNet, IntervalRuleAndDeterminism) {
  const fs::path root = ScanNetFixture("scans_test", "scene0707_00");
  MakeListsOptions o;
  o.dataset = "scannet";
  o.root = root.string();
  const PairList l = MakePairList(o);  // scenes: every folder of scans_test
  ASSERT_EQ(l.pairs_per_scene.size(), 1u);
  std::map<int, int> per_interval;
  std::set<long> firsts;
  for (const auto& r : l.rows) {
    const int d = std::stoi(r[Col(l, "frame_interval")]);
    const auto frame = [](const std::string& p) { return std::stol(fs::path(p).stem().string()); };
    const long a = frame(r[Col(l, "image1")]), b = frame(r[Col(l, "image2")]);
    EXPECT_EQ(b, a + d);
    EXPECT_LT(a, 400 - d) << "first frame outside frames[:-d]";  // ids 0..399, 150 missing
    EXPECT_TRUE(firsts.insert(a).second) << "frame " << a << " drawn for two intervals";
    EXPECT_NE(a, 57);
    EXPECT_NE(b, 57);
    EXPECT_NE(b, 150);
    EXPECT_EQ(r[Col(l, "calib1")], "scans_test/scene0707_00/pose/" + std::to_string(a) + ".txt");
    EXPECT_EQ(r[Col(l, "depth2")], "scans_test/scene0707_00/depth/" + std::to_string(b) + ".png");
    ++per_interval[d];
  }
  // 74 drawn per interval; only pairs touching frames 57 or 150 (at most 3 per interval) drop.
  for (int d : {10, 30, 60}) {
    EXPECT_LE(per_interval[d], 74);
    EXPECT_GE(per_interval[d], 71);
  }
  EXPECT_EQ(MakePairList(o).rows, l.rows);
  o.seed = 3;
  EXPECT_NE(MakePairList(o).rows, l.rows);
  // The output loads in `ness eval pose` (camera->world pose files, intrinsic_color.txt).
  WritePairListCsv((root / "test_pairs.csv").string(), l);
  const auto pairs = LoadPosePairs((root / "test_pairs.csv").string());
  ASSERT_EQ(pairs.size(), l.rows.size());
  EXPECT_EQ(pairs[0].category, l.rows[0][1]);
  EXPECT_DOUBLE_EQ(pairs[0].K0(0, 0), 1170.0);
}

TEST(MakeListsScanNet, SceneListValSplitAndErrors) {
  const fs::path root = ScanNetFixture("scans", "scene0011_00");
  test::WriteFile(root / "scannetv2_val.txt", "scene0011_00\n");
  MakeListsOptions o;
  o.dataset = "scannet";
  o.root = root.string();
  o.split = "val";
  const PairList l = MakePairList(o);
  EXPECT_LE(l.rows.size(), 27u);  // 9 per interval
  EXPECT_GE(l.rows.size(), 21u);
  EXPECT_EQ(l.rows[0][Col(l, "image1")].rfind("scans/scene0011_00/color/", 0), 0u);
  test::WriteFile(root / "scannetv2_val.txt", "scene0011_00\nscene0999_00\n");
  test::ExpectIoErrorWith([&] { MakePairList(o); }, {"scene0999_00", "pose"});
  test::WriteFile(root / "scannetv2_val.txt", "scene0011_00\n");
  test::WriteFile(root / "scans/scene0011_00/pose/3.txt", "1 0 0 0\n0 1 x 0\n0 0 1 0\n0 0 0 1\n");
  o.samples = 1000;  // draws every frame, including 3
  test::ExpectIoErrorWith([&] { MakePairList(o); }, {"3.txt:2", "'x'"});
}

// ---------------------------------------------------------------- IMC-PT

void WriteCalibH5(const fs::path& p) {
  pose_internal::WriteH5Doubles(p.string(),
                                {{"R", {9}, {1, 0, 0, 0, 1, 0, 0, 0, 1}},
                                 {"T", {3}, {0, 0, 1}},
                                 {"K", {9}, {700, 0, 400, 0, 700, 300, 0, 0, 1}}});
}

TEST(MakeListsImcPt, ValPairsFromVisibilityKeys) {
  const fs::path fx = Fixtures();
  const fs::path root = fx / "imcpt";
  for (int k = 0; k < 5; ++k) {
    const std::string name = "00" + std::to_string(k) + "_" + std::to_string(1000 + k);
    WriteCalibH5(root / "reichstag/set_100/calibration" / ("calibration_" + name + ".h5"));
  }
  MakeListsOptions o;
  o.dataset = "imcpt";
  o.split = "val";
  o.root = root.string();
  o.scenes = {"reichstag"};
  const PairList l = MakePairList(o);
  ASSERT_EQ(l.rows.size(), 4u);
  EXPECT_EQ(l.rows[0][Col(l, "image1")], "reichstag/set_100/images/000_1000.jpg");
  EXPECT_EQ(l.rows[0][Col(l, "image2")], "reichstag/set_100/images/001_1001.jpg");
  EXPECT_EQ(l.rows[3][Col(l, "image1")], "reichstag/set_100/images/004_1004.jpg");
  EXPECT_EQ(l.rows[3][Col(l, "calib2")], "reichstag/set_100/calibration/calibration_002_1002.h5");
  WritePairListCsv((root / "val_pairs.csv").string(), l);
  EXPECT_EQ(LoadPosePairs((root / "val_pairs.csv").string()).size(), 4u);
  fs::remove(root / "reichstag/set_100/calibration/calibration_004_1004.h5");
  test::ExpectIoErrorWith([&] { MakePairList(o); }, {"calibration_004_1004.h5", "keys-th-0.1.npy"});
  o.root = (fx / "imcpt_bad").string();
  test::ExpectIoErrorWith([&] { MakePairList(o); }, {"keys-th-0.1.npy", "element 1", "'nodash'"});
  o.scenes = {"sacre_coeur"};
  test::ExpectIoErrorWith([&] { MakePairList(o); }, {"sacre_coeur", "keys-th-0.1.npy"});
}

// COLMAP images.bin / cameras.bin, written per the format (little-endian).
template <typename T>
void Put(std::string* b, T v) {
  b->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

struct ModelImage {
  uint32_t id;
  Eigen::Quaterniond q;
  Eigen::Vector3d t;
  std::string name;
};

void WriteColmapModel(const fs::path& dir, const std::vector<ModelImage>& images, int model) {
  std::string cams;
  Put<uint64_t>(&cams, 1);
  Put<uint32_t>(&cams, 1);
  Put<int32_t>(&cams, model);
  Put<uint64_t>(&cams, 800);
  Put<uint64_t>(&cams, 600);
  std::vector<double> params = {710, 401, 299};                 // SIMPLE_PINHOLE
  if (model == 1) params = {710, 712, 401, 299};                // PINHOLE
  if (model == 4) params = {710, 712, 401, 299, 0.1, 0, 0, 0};  // OPENCV (distorted)
  for (double p : params) Put(&cams, p);
  test::WriteFile(dir / "cameras.bin", cams);
  std::string ims;
  Put<uint64_t>(&ims, images.size());
  for (const auto& im : images) {
    Put(&ims, im.id);
    for (double v : {im.q.w(), im.q.x(), im.q.y(), im.q.z()}) Put(&ims, v);
    for (int k = 0; k < 3; ++k) Put(&ims, im.t[k]);
    Put<uint32_t>(&ims, 1);
    ims += im.name;
    ims += '\0';
    Put<uint64_t>(&ims, 2);  // two 2D points
    for (int k = 0; k < 2; ++k) {
      Put(&ims, 1.5 * k);
      Put(&ims, 2.5);
      Put<int64_t>(&ims, -1);
    }
  }
  test::WriteFile(dir / "images.bin", ims);
}

TEST(MakeListsImcPt, TestPairsFromCovisibilityAndColmapModel) {
  const fs::path fx = Fixtures();
  for (int proto : {2, 4}) {
    const fs::path root = fx / ("p" + std::to_string(proto));
    const fs::path dense = root / "british_museum/dense";
    std::vector<ModelImage> images;
    for (uint32_t id = 1; id <= 4; ++id) {
      const Eigen::Quaterniond q(
          Eigen::AngleAxisd(0.1 * id, Eigen::Vector3d(0.2, 1, 0.1 * id).normalized()));
      // Scaled (non-unit) quaternion: the reader normalises it.
      images.push_back({id,
                        Eigen::Quaterniond(q.coeffs() * 1.5),
                        {0.3 * id, -0.1, 2.0},
                        "im" + std::to_string(id) + ".jpg"});
    }
    WriteColmapModel(dense / "sparse", images, 1);
    fs::create_directories(dense / "stereo");
    fs::copy_file(fx / ("imcpt_pickle" + std::to_string(proto)) / "pairs.h5",
                  dense / "stereo/pairs-dilation-0.00-fixed2.h5");
    for (const char* n : {"im1.jpg", "im2.jpg", "im3.jpg"})  // im4 is not a test image
      test::WriteFile(root / "imw-2020-test/british_museum" / n, "");
    MakeListsOptions o;
    o.dataset = "imcpt";
    o.root = root.string();
    o.scenes = {"british_museum"};
    const PairList l = MakePairList(o);
    // Kept: (1, 2), (2, 3), (2, 1): vis strictly > 0.1, both test images. Sorted by names.
    ASSERT_EQ(l.rows.size(), 3u) << "protocol " << proto;
    const std::vector<std::pair<std::string, std::string>> want = {
        {"im1.jpg", "im2.jpg"}, {"im2.jpg", "im1.jpg"}, {"im2.jpg", "im3.jpg"}};
    for (size_t k = 0; k < 3; ++k) {
      EXPECT_EQ(l.rows[k][Col(l, "image1")], "british_museum/dense/images/" + want[k].first);
      EXPECT_EQ(l.rows[k][Col(l, "image2")], "british_museum/dense/images/" + want[k].second);
    }
    EXPECT_EQ(l.rows[0][Col(l, "calib1")], "british_museum/dense/calibration/im1.h5");
    EXPECT_EQ(l.rows[0][Col(l, "depth2")],
              "british_museum/dense/stereo/depth_maps_clean_300_th_0.10/im2.h5");
    EXPECT_EQ(l.calibration_files_written, 3);
    WritePairListCsv((root / "test_pairs.csv").string(), l);
    const auto pairs = LoadPosePairs((root / "test_pairs.csv").string());
    ASSERT_EQ(pairs.size(), 3u);
    // Ground truth from the model: x = R_i X + t_i, relative R2 R1^T, t2 - R2 R1^T t1.
    const Eigen::Matrix3d R1 = images[0].q.normalized().toRotationMatrix();
    const Eigen::Matrix3d R2 = images[1].q.normalized().toRotationMatrix();
    const Eigen::Matrix3d R = R2 * R1.transpose();
    const Eigen::Vector3d t = images[1].t - R * images[0].t;
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(pairs[0].T_0to1.t[i], t[i], 1e-12);
      for (int j = 0; j < 3; ++j) EXPECT_NEAR(pairs[0].T_0to1.R(i, j), R(i, j), 1e-12);
    }
    EXPECT_DOUBLE_EQ(pairs[0].K0(0, 0), 710.0);
    EXPECT_DOUBLE_EQ(pairs[0].K0(1, 1), 712.0);
    EXPECT_DOUBLE_EQ(pairs[0].K0(0, 2), 401.0);
    // A looser visibility threshold keeps (1, 3) (vis1 = 0.1) too.
    o.min_visibility = 0.05;
    EXPECT_EQ(MakePairList(o).rows.size(), 4u);
    o.min_visibility = 0.1;
    // Errors name the file: a truncated images.bin, a distorted camera model, no test list.
    WriteColmapModel(dense / "sparse", images, 4);  // OPENCV: 8 params, not undistorted
    test::ExpectIoErrorWith([&] { MakePairList(o); }, {"cameras.bin", "model 4"});
    std::string ims = test::ReadFile(dense / "sparse/images.bin");
    test::WriteFile(dense / "sparse/images.bin", ims.substr(0, ims.size() - 10));
    test::ExpectIoErrorWith([&] { MakePairList(o); }, {"images.bin", "truncated"});
    WriteColmapModel(dense / "sparse", images, 1);
    fs::remove_all(root / "imw-2020-test");
    test::ExpectIoErrorWith([&] { MakePairList(o); }, {"imw-2020-test"});
    test::WriteFile(dense / "stereo/pairs-dilation-0.00-fixed2.h5", "garbage");
    test::ExpectIoErrorWith([&] { MakePairList(o); }, {"pairs-dilation-0.00-fixed2.h5"});
  }
}

// ---------------------------------------------------------------- .npz calibration

TEST(NpzCalibration, NumpyStoredAndDeflatedArchives) {
  const fs::path fx = Fixtures();
  test::WriteFile(fx / "calib/pairs.csv",
                  ",scene_name,image1,image2,depth1,depth2,calib1,calib2\n"
                  "0,s,a.jpg,b.jpg,a.h5,b.h5,stored.npz,deflated.npz\n");
  const auto pairs = LoadPosePairs((fx / "calib/pairs.csv").string());
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_DOUBLE_EQ(pairs[0].K0(1, 1), 503.0);
  EXPECT_DOUBLE_EQ(pairs[0].K1(0, 2), 320.0);
  // Same extrinsics (float64 vs float32): relative rotation ~ identity, t ~ 0.
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(pairs[0].T_0to1.t[i], 0.0, 1e-6);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(pairs[0].T_0to1.R(i, j), i == j ? 1.0 : 0.0, 1e-6);
  }
  test::WriteFile(fx / "calib/bad.csv",
                  ",scene_name,image1,image2,depth1,depth2,calib1,calib2\n"
                  "0,s,a.jpg,b.jpg,a.h5,b.h5,stored.npz,nointr.npz\n");
  test::ExpectIoErrorWith([&] { LoadPosePairs((fx / "calib/bad.csv").string()); },
                          {"bad.csv:2", "nointr.npz", "intrinsics"});
  // A flipped byte in a stored entry fails the CRC check.
  std::string bytes = test::ReadFile(fx / "calib/stored.npz");
  bytes[200] ^= 1;
  test::WriteFile(fx / "calib/nointr.npz", bytes);
  test::ExpectIoErrorWith([&] { LoadPosePairs((fx / "calib/bad.csv").string()); },
                          {"nointr.npz", "CRC"});
}

}  // namespace
}  // namespace ness
