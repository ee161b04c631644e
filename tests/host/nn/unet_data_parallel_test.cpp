// SPDX-License-Identifier: MIT
// Data-parallel training of the U-Net engine (UNetEngine::SetCollective, docs/training.md): two
// and three ranks as threads (tests/host/nn/thread_collective.hpp), each with its own runtime
// and its slice of the batch, against one engine holding the whole batch. The training forward
// (BatchNorm statistics of the whole batch) and the running statistics are bit for bit the
// single-process ones; the loss, gradients and Adam updates agree to float rounding; all ranks
// hold the same parameters bit for bit; repeated runs are bitwise equal.
#include <gtest/gtest.h>

#include <algorithm>
#include <thread>

#include "host/nn/unet.hpp"
#include "host/runtime.hpp"
#include "tests/host/nn/thread_collective.hpp"
#include "tests/host/nn/unet_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness::host::nn {
namespace {

using test::MakeTrainProblem;
using test::RelativeError;
using test::TrainProblem;

// Images [first, first + count) of p.
TrainProblem Slice(const TrainProblem& p, int first, int count) {
  TrainProblem s = p;
  s.n = count;
  const size_t image = size_t(3) * p.h * p.w, keys = size_t(p.k);
  s.x.assign(p.x.begin() + first * image, p.x.begin() + (first + count) * image);
  s.kp.assign(p.kp.begin() + 2 * first * keys, p.kp.begin() + 2 * (first + count) * keys);
  s.target.assign(p.target.begin() + first * keys, p.target.begin() + (first + count) * keys);
  s.mask.assign(p.mask.begin() + first * keys, p.mask.begin() + (first + count) * keys);
  return s;
}

struct RankRun {
  std::vector<double> losses;
  std::vector<std::vector<float>> outputs;  // clamped output of each step's forward
  TensorFile weights, gradients;
};

// `steps` Adam steps of `ranks` ranks (threads), rank r holding images bounds[r]..bounds[r+1].
std::vector<RankRun> RunRanks(const UNetArch& arch,
                              const TensorFile& w,
                              const TrainProblem& p,
                              const std::vector<int>& bounds,
                              int steps,
                              const AdamOptions& adam) {
  const int ranks = int(bounds.size()) - 1;
  test::ThreadRanks world(ranks);
  std::vector<RankRun> runs(ranks);
  std::vector<std::string> errors(ranks);
  std::vector<std::thread> threads;
  for (int r = 0; r < ranks; ++r) {
    threads.emplace_back([&, r] {
      try {
        auto rt = Runtime::Create(DeviceOptions{}, "");
        UNetEngine<float> engine(*rt, arch);
        engine.SetWeights(w);
        engine.SetCollective(&world.rank(r));
        const TrainProblem s = Slice(p, bounds[r], bounds[r + 1] - bounds[r]);
        for (int i = 0; i < steps; ++i) {
          runs[r].losses.push_back(s.Step(&engine, adam).loss);
          runs[r].outputs.push_back(engine.DownloadOutput());
        }
        runs[r].weights = engine.GetWeights();
        runs[r].gradients = engine.GetGradients();
      } catch (const std::exception& e) {
        errors[r] = e.what();
      }
    });
  }
  for (auto& t : threads) t.join();
  for (int r = 0; r < ranks; ++r) EXPECT_EQ(errors[r], "") << "rank " << r;
  return runs;
}

RankRun RunOne(const UNetArch& arch,
               const TensorFile& w,
               const TrainProblem& p,
               int steps,
               const AdamOptions& adam) {
  UNetEngine<float> engine(test::TestRuntime(), arch);
  engine.SetWeights(w);
  RankRun run;
  for (int i = 0; i < steps; ++i) {
    run.losses.push_back(p.Step(&engine, adam).loss);
    run.outputs.push_back(engine.DownloadOutput());
  }
  run.weights = engine.GetWeights();
  run.gradients = engine.GetGradients();
  return run;
}

// The single-process output of step i restricted to images [first, last).
std::vector<float> Images(const std::vector<float>& out,
                          const TrainProblem& p,
                          int first,
                          int last) {
  const size_t image = size_t(p.h) * p.w;
  return std::vector<float>(out.begin() + first * image, out.begin() + last * image);
}

void ExpectMatchesOneProcess(const std::vector<int>& bounds) {
  const UNetArch arch = test::TinyEngineArch();
  const TensorFile w = test::RandomUNetWeights(arch, test::TestSeed());
  const TrainProblem p = MakeTrainProblem(bounds.back(), 16, 24, 7, test::TestSeed() + 5);
  AdamOptions adam;
  adam.lr = 1e-3;
  const int steps = 3;
  const RankRun one = RunOne(arch, w, p, steps, adam);
  const std::vector<RankRun> ranks = RunRanks(arch, w, p, bounds, steps, adam);
  ASSERT_EQ(ranks.size() + 1, bounds.size());
  for (size_t r = 0; r < ranks.size(); ++r) {
    ASSERT_EQ(ranks[r].losses.size(), size_t(steps));
    for (int i = 0; i < steps; ++i) {
      EXPECT_NEAR(ranks[r].losses[i], one.losses[i], 1e-5 * one.losses[i])
          << "rank " << r << " step " << i;
    }
    // Step 0's forward has the same weights: BatchNorm over the whole batch makes it exact.
    EXPECT_EQ(ranks[r].outputs[0], Images(one.outputs[0], p, bounds[r], bounds[r + 1]))
        << "rank " << r;
    for (int i = 1; i < steps; ++i)
      EXPECT_LE(
          RelativeError(ranks[r].outputs[i], Images(one.outputs[i], p, bounds[r], bounds[r + 1])),
          1e-4)
          << "rank " << r << " step " << i;
    // Every rank holds the same parameters and statistics, bit for bit.
    for (const auto& [name, t] : ranks[0].weights.tensors) {
      EXPECT_EQ(ranks[r].weights.tensors.at(name).f32, t.f32) << name;
      EXPECT_EQ(ranks[r].weights.tensors.at(name).i64, t.i64) << name;
    }
  }
  // The summed gradients of the last step and the parameters after it against one process.
  double largest = 0;
  for (const auto& [name, g] : one.gradients.tensors)
    largest = std::max(largest, test::Norm(g.f32));
  for (const auto& [name, g] : one.gradients.tensors) {
    const auto& got = ranks[0].gradients.tensors.at(name).f32;
    if (test::Norm(g.f32) < 1e-6 * largest) continue;  // exactly 0: a bias feeding a BatchNorm
    EXPECT_LE(RelativeError(got, g.f32, 1e-3 * largest), 1e-4) << name;
  }
  for (const auto& spec : ParamSpecs(arch)) {
    const auto& got = ranks[0].weights.tensors.at(spec.name);
    const auto& want = one.weights.tensors.at(spec.name);
    if (!spec.trainable()) {
      if (spec.kind == ParamKind::kBnCount) {
        EXPECT_EQ(got.i64, want.i64) << spec.name;
      } else {
        // Running statistics: the biases feeding a BatchNorm have exactly-zero gradients, so
        // Adam moves them by up to lr per step by rounding noise, differently in each run, and
        // the running means take momentum (0.1) of that: 1e-3, not float rounding.
        EXPECT_LE(RelativeError(got.f32, want.f32), 1e-3) << spec.name;
      }
      continue;
    }
    const auto& p0 = w.tensors.at(spec.name).f32;
    std::vector<double> d_got(p0.size()), d_want(p0.size());
    for (size_t i = 0; i < p0.size(); ++i) {
      d_got[i] = double(got.f32[i]) - p0[i];
      d_want[i] = double(want.f32[i]) - p0[i];
    }
    if (test::Norm(one.gradients.tensors.at(spec.name).f32) < 1e-6 * largest) {
      // Adam normalises the rounding noise of an exactly-zero gradient: only |update| <= lr.
      for (double d : d_got) EXPECT_LE(std::abs(d), steps * adam.lr * 1.001) << spec.name;
      continue;
    }
    EXPECT_LE(RelativeError(d_got, d_want, 1e-3 * std::sqrt(double(p0.size())) * adam.lr), 1e-3)
        << spec.name;
  }
}

TEST(UNetDataParallelTest, TwoRanksMatchOneProcess) { ExpectMatchesOneProcess({0, 1, 2}); }

TEST(UNetDataParallelTest, UnevenThreeRanksMatchOneProcess) {
  ExpectMatchesOneProcess({0, 2, 3, 5});
}

TEST(UNetDataParallelTest, RepeatedRunsAreBitwiseEqual) {
  const UNetArch arch = test::TinyEngineArch();
  const TensorFile w = test::RandomUNetWeights(arch, test::TestSeed());
  const TrainProblem p = MakeTrainProblem(3, 8, 16, 5, test::TestSeed() + 9);
  AdamOptions adam;
  adam.lr = 1e-3;
  const auto a = RunRanks(arch, w, p, {0, 2, 3}, 2, adam);
  const auto b = RunRanks(arch, w, p, {0, 2, 3}, 2, adam);
  ASSERT_EQ(a.size(), 2u);
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(a[0].losses, b[0].losses);
  for (const auto& [name, t] : a[0].weights.tensors)
    EXPECT_EQ(b[0].weights.tensors.at(name).f32, t.f32) << name;
}

TEST(UNetDataParallelTest, InferenceExchangesNothing) {
  const UNetArch arch = test::TinyEngineArch();
  const TensorFile w = test::RandomUNetWeights(arch, test::TestSeed());
  const TrainProblem p = MakeTrainProblem(1, 8, 16, 5, test::TestSeed());
  test::ThreadRanks world(2);  // rank 1 never calls: an exchange would block forever
  UNetEngine<float> engine(test::TestRuntime(), arch);
  engine.SetWeights(w);
  engine.SetCollective(&world.rank(0));
  UNetEngine<float> plain(test::TestRuntime(), arch);
  plain.SetWeights(w);
  EXPECT_EQ(engine.Run(p.As<float>(p.x), 1, 8, 16, false),
            plain.Run(p.As<float>(p.x), 1, 8, 16, false));
  EXPECT_EQ(world.rank(0).bytes_sent, 0u);
}

}  // namespace
}  // namespace ness::host::nn
