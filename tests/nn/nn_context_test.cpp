// SPDX-License-Identifier: MIT
// host/launch/nn/nn_context.hpp: the kernel profile chosen per device and its overrides
// (argument, $NESS_NN_PROFILE), the Winograd tile override ($NESS_NN_WINO_M), tile validation,
// and the clear error for a work-group that the device cannot run.
#include "host/launch/nn/nn_context.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cstdlib>
#include <string>

#include "ness/error.hpp"

#include "host/launch/nn/conv3x3.hpp"
#include "tests/nn/nn_test_util.hpp"

namespace ness {
namespace {

using host::nn::NnContext;
using host::nn::NnProfile;
using host::nn::NnTiles;

// Sets an environment variable for one scope (nullptr: unsets it) and restores it.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    const char* old = std::getenv(name);
    had_ = old != nullptr;
    if (had_) old_ = old;
    if (value) {
      setenv(name, value, 1);
    } else {
      unsetenv(name);
    }
  }
  ~ScopedEnv() {
    if (had_) {
      setenv(name_.c_str(), old_.c_str(), 1);
    } else {
      unsetenv(name_.c_str());
    }
  }

 private:
  std::string name_;
  bool had_ = false;
  std::string old_;
};

// Sets $NESS_NN_PROFILE for one scope and restores it.
class ScopedProfileEnv : public ScopedEnv {
 public:
  explicit ScopedProfileEnv(const char* value) : ScopedEnv("NESS_NN_PROFILE", value) {}
};

TEST(NnProfile, ParseAndName) {
  NnProfile p = NnProfile::kCpu;
  EXPECT_TRUE(host::nn::ParseNnProfile("GPU", &p));
  EXPECT_EQ(p, NnProfile::kGpu);
  EXPECT_TRUE(host::nn::ParseNnProfile("cpu", &p));
  EXPECT_EQ(p, NnProfile::kCpu);
  EXPECT_FALSE(host::nn::ParseNnProfile("fpga", &p));
  EXPECT_FALSE(host::nn::ParseNnProfile("", &p));
  EXPECT_STREQ(host::nn::NnProfileName(NnProfile::kGpu), "gpu");
}

TEST(NnProfile, DeviceTypeDecidesWithoutOverride) {
  ScopedProfileEnv env(nullptr);
  auto& rt = test::TestRuntime();
  const NnTiles tiles = NnTiles::ForDevice(rt);
  EXPECT_EQ(tiles.profile, rt.info().type == "GPU" ? NnProfile::kGpu : NnProfile::kCpu);
}

TEST(NnProfile, EnvironmentAndArgumentOverride) {
  auto& rt = test::TestRuntime();
  {
    ScopedProfileEnv env("gpu");
    EXPECT_EQ(NnTiles::ForDevice(rt).profile, NnProfile::kGpu);
    EXPECT_EQ(NnContext(rt).tiles().profile, NnProfile::kGpu);
    // The argument wins over the environment.
    EXPECT_EQ(NnTiles::ForDevice(rt, "cpu").profile, NnProfile::kCpu);
  }
  {
    ScopedProfileEnv env("cpu");
    EXPECT_EQ(NnTiles::ForDevice(rt).profile, NnProfile::kCpu);
    EXPECT_EQ(NnTiles::ForDevice(rt, "gpu").profile, NnProfile::kGpu);
  }
  {
    ScopedProfileEnv env("");  // empty: as if unset
    EXPECT_EQ(NnTiles::ForDevice(rt).profile, NnTiles::ForDevice(rt, "").profile);
  }
}

TEST(NnProfile, UnknownOverrideIsAClearError) {
  auto& rt = test::TestRuntime();
  {
    ScopedProfileEnv env("tpu");
    try {
      NnTiles::ForDevice(rt);
      FAIL() << "no throw";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("NESS_NN_PROFILE"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("tpu"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(NnTiles::ForDevice(rt, "fast"), InvalidArgument);
}

TEST(NnTiles, ProfileDefaultsAreValidAndChecked) {
  std::string error;
  EXPECT_TRUE(NnTiles::ForProfile(NnProfile::kCpu).Check(&error)) << error;
  EXPECT_TRUE(NnTiles::ForProfile(NnProfile::kGpu).Check(&error)) << error;
  NnTiles bad = NnTiles::ForProfile(NnProfile::kGpu);
  bad.gpu_tile_w = 30;  // not a multiple of gpu_wpx = 4
  EXPECT_FALSE(bad.Check(&error));
  EXPECT_NE(error.find("gpu_tile_w"), std::string::npos);
  bad = NnTiles::ForProfile(NnProfile::kGpu);
  bad.gpu_woc = 2;
  EXPECT_FALSE(bad.Check(&error));
  bad = NnTiles::ForProfile(NnProfile::kGpu);
  bad.gpu_bwdw_kc = 3;
  EXPECT_FALSE(bad.Check(&error));
  NnTiles wino = NnTiles::ForProfile(NnProfile::kCpu);
  wino.wino_m = 3;  // F(2x2, 3x3) or F(4x4, 3x3) only
  EXPECT_FALSE(wino.Check(&error));
  EXPECT_NE(error.find("wino_m"), std::string::npos);
  wino = NnTiles::ForProfile(NnProfile::kCpu);
  wino.wino_train_m = 6;
  EXPECT_FALSE(wino.Check(&error));
  EXPECT_NE(error.find("wino_train_m"), std::string::npos);
  NnContext ctx(test::TestRuntime());
  EXPECT_THROW(ctx.set_tiles(bad), InvalidArgument);
}

TEST(NnTiles, WinogradTileComesFromTheClassOrTheEnvironment) {
  auto& rt = test::TestRuntime();
  ScopedProfileEnv profile(nullptr);
  const NnTiles class_tiles =
      NnTiles::ForProfile(NnProfile::kCpu, host::nn::NnIsaForDevice(rt.info()));
  {
    ScopedEnv env("NESS_NN_WINO_M", nullptr);
    EXPECT_EQ(NnTiles::ForDevice(rt).wino_m, class_tiles.wino_m);
    EXPECT_EQ(NnTiles::ForDevice(rt).wino_train_m, class_tiles.wino_train_m);
  }
  {
    ScopedEnv env("NESS_NN_WINO_M", "");  // empty: as if unset
    EXPECT_EQ(NnTiles::ForDevice(rt).wino_m, class_tiles.wino_m);
  }
  for (const char* m : {"2", "4"}) {  // both tiles, inference and training
    ScopedEnv env("NESS_NN_WINO_M", m);
    EXPECT_EQ(NnTiles::ForDevice(rt).wino_m, std::atoi(m));
    EXPECT_EQ(NnTiles::ForDevice(rt).wino_train_m, std::atoi(m));
    EXPECT_EQ(NnContext(rt).tiles().wino_m, std::atoi(m));
    // The other fields stay the class defaults.
    EXPECT_EQ(NnTiles::ForDevice(rt).wino_tiles, class_tiles.wino_tiles);
  }
  ScopedEnv env("NESS_NN_WINO_M", "3");
  try {
    NnTiles::ForDevice(rt);
    FAIL() << "no throw";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("NESS_NN_WINO_M"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'3'"), std::string::npos) << e.what();
  }
}

TEST(NnTiles, OversizedWorkGroupIsAClearError) {
  auto& rt = test::TestRuntime();
  NnContext ctx(rt);
  NnTiles tiles = NnTiles::ForProfile(NnProfile::kGpu);
  tiles.gpu_tile_w = 256;
  tiles.gpu_wpx = 1;
  tiles.gpu_tile_h = 16;  // 256 x 16 x 4 = 16384 work-items per group: no device allows it
  ctx.set_tiles(tiles);
  test::GuardedTensor<float> x(rt, 1, 16, 4, 4), y(rt, 1, 16, 4, 4);
  test::GuardedArray<float> w(rt, host::nn::Conv3x3PackedForwardCount(16, 16)), b(rt, 16);
  try {
    host::nn::Conv3x3Forward(ctx, x.view(), w.span(), b.span(), y.view());
    FAIL() << "no throw";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("Conv3x3Forward"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("work-group"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ness
