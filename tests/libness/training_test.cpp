// SPDX-License-Identifier: MIT
// ness::Train end to end on a tiny config (width 4, 96 x 96 crops, batch 2): the JSONL log holds
// real step losses and timings, validation (homography mAA of NeSS-ST on sequences generated
// from the validation photos, plus the mean loss) runs every N iterations, best.safetensors is
// a model that NessModel loads, and a resumed run continues where the first stopped.
#include "ness/training.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "ness/error.hpp"
#include "ness/eval/training_validation.hpp"
#include "ness/ness_model.hpp"

#include "tests/libness/training/training_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

std::vector<nlohmann::json> ReadLog(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<nlohmann::json> out;
  std::string line;
  while (std::getline(in, line)) out.push_back(nlohmann::json::parse(line));
  return out;
}

TEST(Train, LogsValidatesKeepsBestAndResumes) {
  const auto dir = test::ScratchDir();
  std::filesystem::create_directories(dir / "train");
  std::filesystem::create_directories(dir / "val");
  test::WriteSyntheticImages(dir / "train", 4, 110);
  for (int i = 0; i < 2; ++i)
    test::WriteSyntheticImage(dir / "val" / ("v" + std::to_string(i) + ".png"), 200, 160, 900 + i);

  TrainingOptions o = test::SmallTrainingOptions(48, 8);
  o.train_list = (dir / "train").string();
  o.val_list = (dir / "val").string();
  o.output_dir = (dir / "run").string();
  o.iterations = 4;
  o.network_width = 4;
  o.learning_rate = 1e-3;
  o.checkpoint_every = 2;
  o.validate_every = 2;
  o.log_every = 1;
  o.val_image_width = 128;
  o.val_image_height = 96;
  o.val_num_keypoints = 128;
  o.val_crops_per_image = 1;
  o.seed = 9;
  int steps = 0;
  const TrainingSummary first = Train(
      o, [&] { return ++steps == 3; }, MakeHomographyValidation(o));
  EXPECT_TRUE(first.interrupted);
  EXPECT_EQ(first.iteration, 3);
  EXPECT_GT(first.iterations_per_second, 0);
  EXPECT_GE(first.data_wait_seconds, 0);
  EXPECT_TRUE(std::isfinite(first.final_loss));

  o.resume = true;
  const TrainingSummary second = Train(o, nullptr, MakeHomographyValidation(o));
  EXPECT_FALSE(second.interrupted);
  EXPECT_EQ(second.first_iteration, 3);
  EXPECT_EQ(second.iteration, 4);

  const auto log = ReadLog(dir / "run" / "log.jsonl");
  int step_lines = 0, validations = 0;
  for (const auto& j : log) {
    if (j["type"] == "step") {
      ++step_lines;
      EXPECT_EQ(j["iteration"].get<long long>(), step_lines);
      EXPECT_GT(j["loss"].get<double>(), 0.0);
      EXPECT_GT(j["keypoints"].get<long long>(), 0);
      EXPECT_GT(j["forward_s"].get<double>(), 0.0);
      EXPECT_GT(j["targets_s"].get<double>(), 0.0);
      EXPECT_GT(j["update_s"].get<double>(), 0.0);
      EXPECT_GE(j["data_wait_s"].get<double>(), 0.0);
    } else {
      ++validations;
      EXPECT_EQ(j["metric"], "h_maa");
      const double maa = j["value"].get<double>();
      EXPECT_GE(maa, 0.0);
      EXPECT_LE(maa, 1.0);
      EXPECT_GT(j["mean_loss"].get<double>(), 0.0);
      EXPECT_GE(j["shi_tomasi_h_maa"].get<double>(), 0.0);
      EXPECT_TRUE(j.contains("h_maa_viewpoint"));
    }
  }
  EXPECT_EQ(step_lines, 4);   // the resumed run continues the log
  EXPECT_EQ(validations, 2);  // at iterations 2 and 4
  // The generated validation benchmark: one sequence per photo, 5 pairs each.
  EXPECT_TRUE(std::filesystem::exists(dir / "run" / "validation" / "hpatches" / "pairs.csv"));
  // best.safetensors holds a checkpoint whose network part loads as a model.
  EXPECT_GE(second.best_iteration, 2);
  auto model = NessModel::Load((dir / "run" / "best_model.safetensors").string());
  cv::Mat img(64, 80, CV_8UC3, cv::Scalar(40, 90, 200));
  const cv::Mat map = model->ComputeMap(img);
  EXPECT_EQ(map.rows, 64);
  EXPECT_EQ(map.cols, 80);
}

TEST(Train, RejectsMissingData) {
  TrainingOptions o;
  o.train_list = "/nonexistent/list.txt";
  o.output_dir = test::ScratchDir().string();
  EXPECT_THROW(Train(o), IoError);
}

TEST(Train, ValidationListNeedsHomographyValidation) {
  TrainingOptions o;
  o.train_list = "/nonexistent/list.txt";
  o.val_list = "/nonexistent/val.txt";
  o.validate_every = 2;
  o.output_dir = test::ScratchDir().string();
  EXPECT_THROW(Train(o), InvalidArgument);
}

}  // namespace
}  // namespace ness
