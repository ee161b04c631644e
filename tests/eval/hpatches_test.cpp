// SPDX-License-Identifier: MIT
// HPatches folder scanning, pair-list parsing on fixtures written here, errors naming the file
// and the line, homography files, and the shipped data_lists/hpatches splits.
#include "ness/eval/hpatches.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "ness/error.hpp"

#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

TEST(HPatchesList, ParsesTheAuthorsColumns) {
  const auto dir = test::ScratchDir();
  test::WriteFile(dir / "pairs.csv",
                  ",scene_name,image1,image2,h1,h2\n"
                  "0,i_a,i_a/1.ppm,i_a/2.ppm,i_a/H_1_2,i_a/H_1_2\n"
                  "\n"
                  "1,v_b,v_b/1.ppm,v_b/6.ppm,v_b/H_1_6,v_b/H_1_6\r\n");
  const auto pairs = ReadHomographyPairList((dir / "pairs.csv").string(), "/data/hp");
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].scene, "i_a");
  EXPECT_TRUE(pairs[0].illumination);
  EXPECT_FALSE(pairs[1].illumination);
  EXPECT_EQ(pairs[1].image2, "/data/hp/v_b/6.ppm");
  EXPECT_EQ(pairs[1].homography, "/data/hp/v_b/H_1_6");
  // Columns in another order, without index and h2.
  test::WriteFile(dir / "b.csv", "h1,image2,image1,scene_name\nx/H,x/2.ppm,x/1.ppm,x\n");
  const auto b = ReadHomographyPairList((dir / "b.csv").string(), "r");
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].image1, "r/x/1.ppm");
}

TEST(HPatchesList, MalformedListsNameFileAndLine) {
  const auto dir = test::ScratchDir();
  const std::string f = (dir / "bad.csv").string();
  test::WriteFile(
      f, ",scene_name,image1,image2,h1,h2\n0,a,a/1.ppm,a/2.ppm,a/H_1_2,a/H_1_2\n1,a,a/1.ppm\n");
  std::string e = test::ErrorOf<IoError>([&] { ReadHomographyPairList(f, "."); });
  EXPECT_NE(e.find(f + ":3:"), std::string::npos) << e;
  EXPECT_NE(e.find("got 3"), std::string::npos) << e;
  test::WriteFile(f, ",scene,image1,image2,h1,h2\n");
  e = test::ErrorOf<IoError>([&] { ReadHomographyPairList(f, "."); });
  EXPECT_NE(e.find(f + ":1:"), std::string::npos) << e;
  EXPECT_NE(e.find("scene_name"), std::string::npos) << e;
  test::WriteFile(f, ",scene_name,image1,image2,h1,h2\n0,a,,a/2.ppm,a/H,a/H\n");
  e = test::ErrorOf<IoError>([&] { ReadHomographyPairList(f, "."); });
  EXPECT_NE(e.find(f + ":2:"), std::string::npos) << e;
  test::WriteFile(f, "");
  EXPECT_NE(test::ErrorOf<IoError>([&] { ReadHomographyPairList(f, "."); }).find(f),
            std::string::npos);
  EXPECT_NE(test::ErrorOf<IoError>([&] {
              ReadHomographyPairList((dir / "none.csv").string(), ".");
            }).find("none.csv"),
            std::string::npos);
}

TEST(HPatchesList, HomographyFiles) {
  const auto dir = test::ScratchDir();
  const std::string f = (dir / "H_1_2").string();
  test::WriteFile(f, "1 0 5\n0 1 -2.5e0\n0 0 1\n");
  const cv::Matx33d h = ReadHomographyFile(f);
  EXPECT_DOUBLE_EQ(h(0, 2), 5);
  EXPECT_DOUBLE_EQ(h(1, 2), -2.5);
  const cv::Matx33d g(0.1, 0.2, 0.3, 0.4, 1.5, 0.6, 0.7, 0.8, 1.9);
  WriteHomographyFile(f, g);
  const cv::Matx33d back = ReadHomographyFile(f);
  for (int i = 0; i < 9; ++i) EXPECT_DOUBLE_EQ(back.val[i], g.val[i]);
  test::WriteFile(f, "1 0 5\n0 1 x\n0 0 1\n");
  std::string e = test::ErrorOf<IoError>([&] { ReadHomographyFile(f); });
  EXPECT_NE(e.find(f + ":2:"), std::string::npos) << e;
  test::WriteFile(f, "1 0 5\n0 1\n");
  EXPECT_NE(test::ErrorOf<IoError>([&] { ReadHomographyFile(f); }).find("found 5"),
            std::string::npos);
  test::WriteFile(f, "0 0 0\n0 0 0\n0 0 0\n");
  EXPECT_NE(test::ErrorOf<IoError>([&] { ReadHomographyFile(f); }).find("singular"),
            std::string::npos);
}

TEST(HPatchesFolder, ScanAndListRoundTrip) {
  const auto dir = test::ScratchDir();
  for (const char* seq : {"v_two", "i_one"}) {
    for (int j = 1; j <= 6; ++j) test::WriteFile(dir / seq / (std::to_string(j) + ".ppm"), "x");
    for (int j = 2; j <= 6; ++j)
      test::WriteFile(dir / seq / ("H_1_" + std::to_string(j)), "1 0 0 0 1 0 0 0 1");
  }
  const auto pairs = ScanHPatchesFolder(dir.string());
  ASSERT_EQ(pairs.size(), 10u);
  EXPECT_EQ(pairs[0].scene, "i_one");
  EXPECT_TRUE(pairs[0].illumination);
  WriteHomographyPairList((dir / "l.csv").string(), dir.string(), pairs);
  const auto back = ReadHomographyPairList((dir / "l.csv").string(), dir.string());
  ASSERT_EQ(back.size(), pairs.size());
  for (size_t i = 0; i < back.size(); ++i) {
    EXPECT_EQ(fs::path(back[i].image2), fs::path(pairs[i].image2).lexically_normal());
    EXPECT_EQ(back[i].illumination, pairs[i].illumination);
  }
  EXPECT_THROW(ScanHPatchesFolder((dir / "v_two").string()), IoError);
  // A pair without its homography (or image) is an error naming the file, not a pair dropped.
  fs::remove(dir / "v_two" / "H_1_4");
  fs::remove(dir / "i_one" / "5.ppm");
  const std::string e = test::ErrorOf<IoError>([&] { ScanHPatchesFolder(dir.string()); });
  EXPECT_NE(e.find("missing: " + (dir / "i_one" / "5.ppm").string() + ", " +
                   (dir / "v_two" / "H_1_4").string()),
            std::string::npos)
      << e;
}

TEST(HPatchesList, ShippedSplits) {
  const std::string root = test::SourceDir() + "/data_lists/hpatches";
  const auto test_pairs = ReadHomographyPairList(root + "/test_pairs.csv", "/hp");
  const auto val_pairs = ReadHomographyPairList(root + "/val_pairs.csv", "/hp");
  EXPECT_EQ(test_pairs.size(), 540u);
  EXPECT_EQ(val_pairs.size(), 40u);
  int illum = 0;
  std::set<std::string> test_scenes, val_scenes;
  for (const auto& p : test_pairs) {
    illum += p.illumination;
    test_scenes.insert(p.scene);
  }
  for (const auto& p : val_pairs) val_scenes.insert(p.scene);
  EXPECT_EQ(illum, 260);
  EXPECT_EQ(test_scenes.size(), 108u);
  const std::set<std::string> excluded = {"i_contruction",
                                          "i_crownnight",
                                          "i_dc",
                                          "i_pencils",
                                          "i_whitebuilding",
                                          "v_artisans",
                                          "v_astronautis",
                                          "v_talent"};
  EXPECT_EQ(val_scenes, excluded);
  for (const auto& s : excluded) EXPECT_EQ(test_scenes.count(s), 0u) << s;
}

}  // namespace
}  // namespace ness
