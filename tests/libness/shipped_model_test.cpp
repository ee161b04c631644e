// SPDX-License-Identifier: MIT
// The shipped model models/ness-st.safetensors: its SHA-256 is the one its model card
// (models/README.md) states, it is the default (DefaultModelPath, $NESS_MODEL overrides it and a
// missing override is a clear error), and NeSS-ST with it detects the bundled image.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>

#include "ness/detector.hpp"
#include "ness/error.hpp"
#include "ness/ness_model.hpp"

#include "host/util/sha256.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

const std::string& ModelPath() {
  static const std::string p = test::SourceDir() + "/models/ness-st.safetensors";
  return p;
}

TEST(ShippedModel, Sha256MatchesTheModelCard) {
  const std::string card = ReadAll(test::SourceDir() + "/models/README.md");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(card, m, std::regex("sha256 \\| `([0-9a-f]{64})`")));
  EXPECT_EQ(host::Sha256Hex(ReadAll(ModelPath())), m[1].str());
}

TEST(ShippedModel, IsTheDefaultAndNessModelOverridesIt) {
  ::unsetenv("NESS_MODEL");
  EXPECT_TRUE(std::filesystem::equivalent(DefaultModelPath(), ModelPath())) << DefaultModelPath();
  const std::string missing = (test::ScratchDir() / "none.safetensors").string();
  ::setenv("NESS_MODEL", missing.c_str(), 1);
  try {
    DefaultModelPath();
    ADD_FAILURE() << "no IoError for a missing $NESS_MODEL";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  ::setenv("NESS_MODEL", ModelPath().c_str(), 1);
  EXPECT_EQ(DefaultModelPath(), ModelPath());
  ::unsetenv("NESS_MODEL");
}

TEST(ShippedModel, NessStDetectsTheBundledImage) {
  const cv::Mat image = cv::imread(test::SourceDir() + "/data/images/building.jpg");
  ASSERT_FALSE(image.empty());
  DetectorOptions o;
  o.kind = DetectorKind::kNessSt;
  o.model_path = ModelPath();
  o.num_keypoints = 2048;
  auto detector = Detector::Create(o);
  const auto keypoints = detector->Detect(image).keypoints;
  ASSERT_EQ(keypoints.size(), 2048u);
  for (const auto& k : keypoints) {
    ASSERT_TRUE(k.x >= 0 && k.x <= image.cols && k.y >= 0 && k.y <= image.rows);
    ASSERT_GT(k.score, 0.0f);  // exp(-NeSS) with NeSS in [0, 32]
    ASSERT_LE(k.score, 1.0f);
  }
}

}  // namespace
}  // namespace ness
