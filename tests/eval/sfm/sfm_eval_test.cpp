// SPDX-License-Identifier: MIT
// `ness eval sfm` through the real COLMAP (Debian's `colmap`, CPU, headless) on a small rendered
// scene: every view registers, the reprojection error is sub-pixel and the aligned cameras match
// the reference; COLMAP's own SIFT runs in the same pipeline; bad roots and a missing COLMAP give
// clear errors.
#include "ness/eval/sfm_eval.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "ness/error.hpp"
#include "ness/eval/sfm_benchmark.hpp"

#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

// Two scenes of 6 views at 400 x 300, textured by four opencv-doc photos; the tests use the
// second (a sideways track: an upright descriptor of fixed size matches across its views).
fs::path MakeScene(const fs::path& dir) {
  const std::string src =
      test::SourceDir() + "/data/debian/root/usr/share/doc/opencv-doc/examples/data";
  fs::create_directories(dir / "photos");
  for (const char* f : {"graf1.png", "baboon.jpg", "fruits.jpg", "building.jpg"})
    fs::copy_file(src + "/" + f, dir / "photos" / f);
  SfmBenchmarkOptions o;
  o.num_scenes = 2;
  o.num_views = 6;
  o.width = 400;
  o.height = 300;
  o.focal_px = 325;
  MakeSfmBenchmark((dir / "photos").string(), (dir / "bench").string(), o);
  return dir / "bench";
}

SfmEvalOptions Options(const fs::path& dir, const std::string& detector) {
  SfmEvalOptions o;
  o.features.detector = detector;
  o.features.num_keypoints = 1024;
  o.work_dir = (dir / ("work_" + detector)).string();
  o.num_threads = 2;
  return o;
}

void ExpectGoodReconstruction(const EvalResult& r) {
  EXPECT_EQ(r.protocol, "sfm");
  EXPECT_EQ(r.num_pairs, 1);
  EXPECT_EQ(r.num_failures, 0);
  const auto all = [&](const char* key) { return r.summaries.at(key).at("all"); };
  EXPECT_EQ(all("registered_fraction"), 1.0) << r.method;
  EXPECT_EQ(r.summaries.at("registered_images").at("scene_001"), 6);
  EXPECT_GT(all("points3d"), 100);
  EXPECT_GT(all("mean_track_length"), 2.0);
  EXPECT_LT(all("reprojection_error_median"), 1.0) << r.method;
  EXPECT_LT(all("rotation_error_max"), 1.0) << r.method;
  EXPECT_LT(all("centre_error_rel_max"), 0.02) << r.method;
}

TEST(SfmEval, ShiTomasiAndColmapSiftReconstructASmallScene) {
  const auto dir = test::ScratchDir();
  const fs::path root = MakeScene(dir);
  EXPECT_EQ(FindSfmScenes(root.string()).size(), 2u);
  const fs::path scene = root / "scene_001";
  EXPECT_EQ(FindSfmScenes(scene.string()), std::vector<std::string>{scene.string()});
  const EvalResult ours = EvaluateSfm(scene.string(), Options(dir, "shi-tomasi"));
  EXPECT_EQ(ours.method, "shi-tomasi+rootsift");
  ExpectGoodReconstruction(ours);
  EXPECT_NE(ours.versions.at("colmap").find("COLMAP"), std::string::npos);
  const EvalResult sift = EvaluateSfm(scene.string(), Options(dir, "colmap-sift"));
  EXPECT_EQ(sift.method, "colmap-sift");
  ExpectGoodReconstruction(sift);
}

// A scene: images/ plus cameras.txt + images.txt in sparse/, sparse/0/, ETH3D's
// dslr_calibration_undistorted/ or the scene folder itself; a root of several scenes lists them
// in name order and skips folders that are not scenes.
TEST(SfmEval, FindsScenesInEveryLayout) {
  const auto dir = test::ScratchDir();
  auto make = [&](const fs::path& scene, const fs::path& model) {
    fs::create_directories(scene / "images");
    fs::create_directories(scene / model);
    std::ofstream(scene / model / "cameras.txt") << "";
    std::ofstream(scene / model / "images.txt") << "";
  };
  make(dir / "d_eth3d", "dslr_calibration_undistorted");
  make(dir / "c_sparse0", "sparse/0");
  make(dir / "b_flat", ".");
  make(dir / "a_sparse", "sparse");
  fs::create_directories(dir / "e_not_a_scene" / "images");
  fs::create_directories(dir / "f_no_images" / "sparse");
  std::ofstream(dir / "f_no_images" / "sparse" / "cameras.txt") << "";
  std::ofstream(dir / "f_no_images" / "sparse" / "images.txt") << "";
  const auto scenes = FindSfmScenes(dir.string());
  ASSERT_EQ(scenes.size(), 4u);
  EXPECT_EQ(fs::path(scenes[0]).filename(), "a_sparse");
  EXPECT_EQ(fs::path(scenes[3]).filename(), "d_eth3d");
  EXPECT_EQ(FindSfmScenes((dir / "d_eth3d").string()).size(), 1u);
  EXPECT_THROW(FindSfmScenes((dir / "e_not_a_scene").string()), IoError);
  EXPECT_THROW(FindSfmScenes((dir / "missing").string()), IoError);
}

TEST(SfmEval, ClearErrors) {
  const auto dir = test::ScratchDir();
  try {
    EvaluateSfm(dir.string(), Options(dir, "shi-tomasi"));
    ADD_FAILURE() << "no scene must be an error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("no scene found"), std::string::npos) << e.what();
  }
  const fs::path root = MakeScene(dir);
  SfmEvalOptions o = Options(dir, "shi-tomasi");
  o.colmap = "/nonexistent/colmap";
  try {
    EvaluateSfm((root / "scene_001").string(), o);
    ADD_FAILURE() << "a missing COLMAP must be an error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/colmap"), std::string::npos) << e.what();
  }
  o = Options(dir, "shi-tomasi");
  o.features.descriptor = "orb";
  EXPECT_THROW(EvaluateSfm(root.string(), o), InvalidArgument);
}

}  // namespace
}  // namespace ness
