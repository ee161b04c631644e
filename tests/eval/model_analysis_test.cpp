// SPDX-License-Identifier: MIT
// Rank and linear correlation helpers of `ness eval model` against hand-computed values.
#include "ness/eval/model_analysis.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace ness {
namespace {

TEST(ModelAnalysis, SpearmanUsesAverageRanksForTies) {
  // Monotone but not linear: Spearman 1, Pearson < 1.
  EXPECT_NEAR(SpearmanCorrelation({1, 2, 3, 4}, {1, 8, 27, 64}), 1.0, 1e-12);
  EXPECT_LT(PearsonCorrelation({1, 2, 3, 4}, {1, 8, 27, 64}), 0.99);
  EXPECT_NEAR(SpearmanCorrelation({1, 2, 3, 4}, {4, 3, 2, 1}), -1.0, 1e-12);
  // Ties: ranks of {1, 2, 2, 3} are {0, 1.5, 1.5, 3}; with b = {0, 1, 2, 3}:
  // Pearson of the ranks = 4.5 / sqrt(4.5 * 5) (hand-computed).
  EXPECT_NEAR(SpearmanCorrelation({1, 2, 2, 3}, {0, 1, 2, 3}), 4.5 / std::sqrt(4.5 * 5), 1e-12);
  EXPECT_EQ(SpearmanCorrelation({1, 1, 1}, {1, 2, 3}), 0.0);  // constant sample
  EXPECT_EQ(SpearmanCorrelation({1}, {1}), 0.0);
}

TEST(ModelAnalysis, OptionsAreValidated) {
  ModelAnalysisOptions o;
  std::string error;
  EXPECT_FALSE(o.Check(&error));  // no model
  o.model = "m.safetensors";
  EXPECT_TRUE(o.Check(&error)) << error;
  o.border = 1;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_NE(error.find("border"), std::string::npos);
}

}  // namespace
}  // namespace ness
