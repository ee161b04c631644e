// SPDX-License-Identifier: MIT
// Tests of training checkpoints: bitwise round trip of every part, model extraction, clear
// errors for truncated / corrupt / foreign files, and a failed write leaving the previous file.
#include "libness/src/training/checkpoint.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "ness/error.hpp"

#include "tests/test_util.hpp"

namespace ness::training {
namespace {

TrainingState SampleState() {
  auto rng = test::TestRng();
  TrainingState s;
  s.iteration = 1234;
  s.adam_step = 1234;
  s.seed = 0xfedcba9876543210ull;
  s.best_metric = 0.4375;
  s.best_iteration = 1000;
  s.config = R"({"batch":7,"crop":560})";
  s.extra["arch"] = "down 16,32 up 16,1 in 3";
  s.model["unet.down_layers.0.0.0.weight"] =
      host::nn::HostTensor::F32({4, 3, 3, 3}, test::RandomFloats(108, rng));
  s.model["unet.down_layers.1.0.num_batches_tracked"] = host::nn::HostTensor::I64({}, {77});
  s.optimizer["adam.m.unet.down_layers.0.0.0.weight"] =
      host::nn::HostTensor::F32({4, 3, 3, 3}, test::RandomFloats(108, rng));
  s.optimizer["adam.v.unet.down_layers.0.0.0.weight"] =
      host::nn::HostTensor::F32({4, 3, 3, 3}, test::RandomFloats(108, rng, 0, 1));
  return s;
}

TEST(Checkpoint, RoundTripIsExact) {
  auto dir = test::ScratchDir();
  const std::string path = (dir / "c.safetensors").string();
  TrainingState a = SampleState();
  WriteCheckpoint(path, a);
  TrainingState b = ReadCheckpoint(path);
  EXPECT_EQ(b.iteration, a.iteration);
  EXPECT_EQ(b.adam_step, a.adam_step);
  EXPECT_EQ(b.seed, a.seed);
  EXPECT_EQ(b.best_metric, a.best_metric);
  EXPECT_EQ(b.best_iteration, a.best_iteration);
  EXPECT_EQ(b.config, a.config);
  EXPECT_EQ(b.extra, a.extra);
  ASSERT_EQ(b.model.size(), 2u);
  ASSERT_EQ(b.optimizer.size(), 2u);
  for (const auto& [k, t] : a.model) {
    EXPECT_EQ(b.model.at(k).shape, t.shape) << k;
    EXPECT_EQ(b.model.at(k).f32, t.f32) << k;
    EXPECT_EQ(b.model.at(k).i64, t.i64) << k;
  }
  for (const auto& [k, t] : a.optimizer) EXPECT_EQ(b.optimizer.at(k).f32, t.f32) << k;
  // NaN best metric (never validated) survives too.
  a.best_metric = std::numeric_limits<double>::quiet_NaN();
  WriteCheckpoint(path, a);
  EXPECT_TRUE(std::isnan(ReadCheckpoint(path).best_metric));
  // The model part is a plain tensor file without optimiser state.
  auto model = ExtractModel(b);
  EXPECT_EQ(model.tensors.size(), 2u);
  EXPECT_EQ(model.tensors.count("train.adam.m.unet.down_layers.0.0.0.weight"), 0u);
}

TEST(Checkpoint, TruncatedOrCorruptFilesGiveClearErrors) {
  auto dir = test::ScratchDir();
  const std::string path = (dir / "c.safetensors").string();
  WriteCheckpoint(path, SampleState());
  const auto size = std::filesystem::file_size(path);
  std::vector<char> bytes(size);
  std::ifstream(path, std::ios::binary).read(bytes.data(), size);
  const std::string truncated = (dir / "truncated.safetensors").string();
  std::ofstream(truncated, std::ios::binary).write(bytes.data(), size / 2);
  try {
    ReadCheckpoint(truncated);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated.safetensors"), std::string::npos) << e.what();
  }
  const std::string garbage = (dir / "garbage.safetensors").string();
  std::ofstream(garbage, std::ios::binary) << "garbage garbage garbage";
  EXPECT_THROW(ReadCheckpoint(garbage), IoError);
  EXPECT_THROW(ReadCheckpoint((dir / "missing.safetensors").string()), IoError);
  // A valid safetensors file that is not a checkpoint.
  host::nn::TensorFile plain;
  plain.tensors["w"] = host::nn::HostTensor::F32({2}, {1, 2});
  const std::string foreign = (dir / "model.safetensors").string();
  host::nn::WriteSafetensors(foreign, plain);
  try {
    ReadCheckpoint(foreign);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("not a ness training checkpoint"), std::string::npos);
  }
}

TEST(Checkpoint, FailedWriteKeepsThePreviousCheckpoint) {
  auto dir = test::ScratchDir();
  const std::string path = (dir / "c.safetensors").string();
  TrainingState good = SampleState();
  WriteCheckpoint(path, good);
  TrainingState bad = SampleState();
  bad.iteration = 9999;
  bad.model["broken"] = host::nn::HostTensor::F32({5}, {1, 2});  // values do not match the shape
  EXPECT_ANY_THROW(WriteCheckpoint(path, bad));
  bad.model.erase("broken");
  bad.model["train.reserved"] = host::nn::HostTensor::F32({1}, {1});
  EXPECT_THROW(WriteCheckpoint(path, bad), InvalidArgument);
  EXPECT_EQ(ReadCheckpoint(path).iteration, good.iteration);
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos)
        << "temporary file left behind: " << entry.path();
  }
}

}  // namespace
}  // namespace ness::training
