// SPDX-License-Identifier: MIT
// Tests of the training loop with a small host model (toy_train_model.hpp): same seed => same
// loss curve; interrupted (stop request or crash) + resumed == uninterrupted, bitwise; resume
// refuses other options; best checkpoint by validation; JSONL log contents.
#include "libness/src/training/training_loop.hpp"

#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <nlohmann/json.hpp>

#include "ness/error.hpp"

#include "tests/libness/training/toy_train_model.hpp"
#include "tests/libness/training/training_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness::training {
namespace {

LoopOptions Options(const std::filesystem::path& dir, long long iterations) {
  LoopOptions o;
  o.iterations = iterations;
  o.checkpoint_every = 5;
  o.validate_every = 0;
  o.log_every = 1000;
  o.output_dir = dir.string();
  o.seed = 42;
  o.config = R"({"toy":1})";
  o.scheduler.crop_size = 32;
  o.scheduler.batch_size = 2;
  o.scheduler.num_workers = 2;
  return o;
}

std::vector<float> FinalWeights(const std::string& dir) {
  return ReadCheckpoint(CheckpointPath(dir)).model.at("toy.weight").f32;
}

std::vector<double> LoggedLosses(const std::string& dir) {
  std::ifstream in(LogPath(dir));
  std::vector<double> out;
  std::string line;
  while (std::getline(in, line)) {
    auto j = nlohmann::json::parse(line);
    if (j["type"] == "step") out.push_back(j["loss"].get<double>());
  }
  return out;
}

using TrainingLoop = test::SyntheticImagesTest<5, 40>;

// The uninterrupted run of `iterations` steps into dir / "ref", that the others must equal.
LoopSummary RunReference(const std::vector<std::string>& images,
                         const std::filesystem::path& dir,
                         long long iterations) {
  test::ToyTrainModel ref;
  return RunTrainingLoop(ref, images, Options(dir / "ref", iterations));
}

TEST_F(TrainingLoop, SameSeedSameLossCurveAndItLearns) {
  test::ToyTrainModel a, b;
  auto sa = RunTrainingLoop(a, images_, Options(dir_ / "a", 20));
  auto ob = Options(dir_ / "b", 20);
  ob.scheduler.num_workers = 3;
  auto sb = RunTrainingLoop(b, images_, ob);
  ASSERT_EQ(sa.losses.size(), 20u);
  EXPECT_EQ(sa.losses, sb.losses);  // bitwise
  EXPECT_EQ(FinalWeights((dir_ / "a").string()), FinalWeights((dir_ / "b").string()));
  EXPECT_LT(sa.losses.back(), sa.losses.front());
  EXPECT_EQ(LoggedLosses((dir_ / "a").string()), sa.losses);
  test::ToyTrainModel c;
  auto oc = Options(dir_ / "c", 20);
  oc.seed = 43;
  EXPECT_NE(RunTrainingLoop(c, images_, oc).losses, sa.losses);
}

TEST_F(TrainingLoop, StopRequestThenResumeEqualsUninterrupted) {
  const LoopSummary full = RunReference(images_, dir_, 17);

  const auto run = (dir_ / "run").string();
  test::ToyTrainModel first;
  int steps = 0;
  auto s1 =
      RunTrainingLoop(first, images_, Options(run, 17), nullptr, [&] { return ++steps == 7; });
  EXPECT_TRUE(s1.interrupted);
  EXPECT_EQ(s1.iteration, 7);
  EXPECT_EQ(ReadCheckpoint(CheckpointPath(run)).iteration, 7);  // checkpoint at the stop

  test::ToyTrainModel second;  // a fresh process would start from a fresh model
  auto o = Options(run, 17);
  o.resume = true;
  auto s2 = RunTrainingLoop(second, images_, o);
  EXPECT_EQ(s2.first_iteration, 7);
  std::vector<double> joined = s1.losses;
  joined.insert(joined.end(), s2.losses.begin(), s2.losses.end());
  EXPECT_EQ(joined, full.losses);
  EXPECT_EQ(FinalWeights(run), FinalWeights((dir_ / "ref").string()));
  EXPECT_EQ(ReadCheckpoint(CheckpointPath(run)).adam_step, 17);
  EXPECT_EQ(LoggedLosses(run), full.losses);
}

TEST_F(TrainingLoop, CrashBetweenCheckpointsResumesFromTheLastOne) {
  const LoopSummary full = RunReference(images_, dir_, 16);
  const auto run = (dir_ / "run").string();
  test::ToyTrainModel first;
  int steps = 0;
  // Dies after step 13 without a final checkpoint (the last one was at 10).
  EXPECT_THROW(RunTrainingLoop(first,
                               images_,
                               Options(run, 16),
                               nullptr,
                               [&]() -> bool {
                                 if (++steps == 13) throw IoError("simulated crash");
                                 return false;
                               }),
               IoError);
  EXPECT_EQ(ReadCheckpoint(CheckpointPath(run)).iteration, 10);
  test::ToyTrainModel second;
  auto o = Options(run, 16);
  o.resume = true;
  auto s2 = RunTrainingLoop(second, images_, o);
  EXPECT_EQ(s2.first_iteration, 10);
  EXPECT_EQ(FinalWeights(run), FinalWeights((dir_ / "ref").string()));
  EXPECT_EQ(LoggedLosses(run), full.losses);  // steps 11..13 of the crashed run were dropped
}

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

TEST_F(TrainingLoop, SigintHandlerFlagStopsCleanly) {
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  struct sigaction old {};
  sigaction(SIGINT, &sa, &old);
  test::ToyTrainModel model;
  int steps = 0;
  auto s = RunTrainingLoop(model, images_, Options(dir_ / "sig", 30), nullptr, [&] {
    if (++steps == 4) std::raise(SIGINT);
    return g_stop != 0;
  });
  sigaction(SIGINT, &old, nullptr);
  g_stop = 0;
  EXPECT_TRUE(s.interrupted);
  EXPECT_EQ(ReadCheckpoint(CheckpointPath((dir_ / "sig").string())).iteration, 4);
}

TEST_F(TrainingLoop, ResumeRefusesOtherOptionsAndFreshRunRefusesOldDir) {
  test::ToyTrainModel a;
  RunTrainingLoop(a, images_, Options(dir_ / "x", 5));
  test::ToyTrainModel b;
  EXPECT_THROW(RunTrainingLoop(b, images_, Options(dir_ / "x", 8)), InvalidArgument);
  auto o = Options(dir_ / "x", 8);
  o.resume = true;
  o.config = R"({"toy":2})";
  EXPECT_THROW(RunTrainingLoop(b, images_, o), InvalidArgument);
  o.config = R"({"toy":1})";
  o.seed = 7;
  EXPECT_THROW(RunTrainingLoop(b, images_, o), InvalidArgument);
}

TEST_F(TrainingLoop, CorruptCheckpointOnResumeIsAClearError) {
  test::ToyTrainModel a;
  const auto run = (dir_ / "c").string();
  RunTrainingLoop(a, images_, Options(run, 5));
  std::filesystem::resize_file(CheckpointPath(run), 40);
  auto o = Options(run, 8);
  o.resume = true;
  test::ToyTrainModel b;
  try {
    RunTrainingLoop(b, images_, o);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("checkpoint.safetensors"), std::string::npos) << e.what();
  }
}

TEST_F(TrainingLoop, KeepsTheBestCheckpointByValidation) {
  const double scores[] = {0.3, 0.5, 0.4, 0.45};
  int calls = 0;
  Validator v = [&](TrainModel&) { return ValidationResult{"h_maa", scores[calls++], true}; };
  auto o = Options(dir_ / "v", 12);
  o.validate_every = 3;
  test::ToyTrainModel model;
  auto s = RunTrainingLoop(model, images_, o, v);
  EXPECT_EQ(calls, 4);
  EXPECT_EQ(s.best_iteration, 6);
  EXPECT_DOUBLE_EQ(s.best_metric, 0.5);
  auto best = ReadCheckpoint(BestCheckpointPath(o.output_dir));
  EXPECT_EQ(best.iteration, 6);
  EXPECT_DOUBLE_EQ(best.best_metric, 0.5);
  EXPECT_EQ(ReadCheckpoint(CheckpointPath(o.output_dir)).best_iteration, 6);
  // Lower-is-better metrics (mean loss) pick the minimum.
  calls = 0;
  Validator loss = [&](TrainModel&) {
    return ValidationResult{"mean_loss", scores[calls++], false};
  };
  test::ToyTrainModel m2;
  auto o2 = Options(dir_ / "w", 12);
  o2.validate_every = 3;
  EXPECT_EQ(RunTrainingLoop(m2, images_, o2, loss).best_iteration, 3);
}

}  // namespace
}  // namespace ness::training
