// SPDX-License-Identifier: MIT
// host/launch/nn/nn_tuning.hpp: the tuned-tiles JSON store (round trip, several devices, bad
// files ignored), NnTiles::ForDevice reading it next to the program cache, and a tiny search.
#include "host/launch/nn/nn_tuning.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <fstream>

#include "ness/error.hpp"

#include "tests/test_util.hpp"

namespace ness {
namespace {

using host::nn::NnProfile;
using host::nn::NnTiles;

DeviceInfo FakeDevice(const std::string& name) {
  DeviceInfo d;
  d.name = name;
  d.driver_version = "1.2.3";
  return d;
}

TEST(TunedTiles, RoundTripKeepsOtherDevices) {
  const std::string path = (test::ScratchDir() / "sub" / "nn_tiles.json").string();
  NnTiles a = NnTiles::ForProfile(NnProfile::kCpu);
  a.conv_owb = 8;
  a.bwdw_icb = 4;
  NnTiles b = NnTiles::ForProfile(NnProfile::kGpu);
  b.gpu_tile_w = 16;
  b.gpu_wpx = 2;
  b.gpu_bwdw_kc = 8;
  host::nn::StoreTunedTiles(path, FakeDevice("A"), a);
  host::nn::StoreTunedTiles(path, FakeDevice("B"), b);
  NnTiles got;
  ASSERT_TRUE(host::nn::LoadTunedTiles(path, FakeDevice("A"), &got));
  EXPECT_EQ(got.profile, NnProfile::kCpu);
  EXPECT_EQ(got.conv_owb, 8);
  EXPECT_EQ(got.bwdw_icb, 4);
  ASSERT_TRUE(host::nn::LoadTunedTiles(path, FakeDevice("B"), &got));
  EXPECT_EQ(got.profile, NnProfile::kGpu);
  EXPECT_EQ(got.gpu_tile_w, 16);
  EXPECT_EQ(got.gpu_wpx, 2);
  EXPECT_EQ(got.gpu_bwdw_kc, 8);
  // Same name, other driver: another key.
  DeviceInfo other = FakeDevice("A");
  other.driver_version = "9";
  EXPECT_FALSE(host::nn::LoadTunedTiles(path, other, &got));
  EXPECT_FALSE(host::nn::LoadTunedTiles("", FakeDevice("A"), &got));
}

TEST(TunedTiles, BadFilesAndEntriesAreIgnored) {
  const auto dir = test::ScratchDir();
  const std::string path = (dir / "nn_tiles.json").string();
  NnTiles got = NnTiles::ForProfile(NnProfile::kCpu);
  got.conv_owb = 3;
  auto write = [&](const std::string& text) { std::ofstream(path) << text; };
  write("{ not json");
  EXPECT_FALSE(host::nn::LoadTunedTiles(path, FakeDevice("A"), &got));
  write(R"({"format": "other", "devices": {}})");
  EXPECT_FALSE(host::nn::LoadTunedTiles(path, FakeDevice("A"), &got));
  write(R"({"format": "ness-nn-tiles-v1", "devices": {"A | 1.2.3": {"profile": "tpu"}}})");
  EXPECT_FALSE(host::nn::LoadTunedTiles(path, FakeDevice("A"), &got));
  write(R"({"format": "ness-nn-tiles-v1", "devices": {"A | 1.2.3":
           {"profile": "cpu", "conv_owb": "big"}}})");
  EXPECT_FALSE(host::nn::LoadTunedTiles(path, FakeDevice("A"), &got));
  write(R"({"format": "ness-nn-tiles-v1", "devices": {"A | 1.2.3":
           {"profile": "cpu", "conv_owb": 99}}})");  // fails NnTiles::Check
  EXPECT_FALSE(host::nn::LoadTunedTiles(path, FakeDevice("A"), &got));
  EXPECT_EQ(got.conv_owb, 3);  // untouched
  // Missing fields keep the profile defaults.
  write(R"({"format": "ness-nn-tiles-v1", "devices": {"A | 1.2.3":
           {"profile": "cpu", "conv_owb": 12}}})");
  ASSERT_TRUE(host::nn::LoadTunedTiles(path, FakeDevice("A"), &got));
  EXPECT_EQ(got.conv_owb, 12);
  EXPECT_EQ(got.bwdw_icb, NnTiles().bwdw_icb);
  // A corrupt file is replaced by a store.
  write("garbage");
  host::nn::StoreTunedTiles(path, FakeDevice("A"), NnTiles::ForProfile(NnProfile::kCpu));
  EXPECT_TRUE(host::nn::LoadTunedTiles(path, FakeDevice("A"), &got));
}

TEST(TunedTiles, ForDeviceReadsTheFileNextToTheProgramCache) {
  const char* env = std::getenv("NESS_NN_PROFILE");
  ASSERT_TRUE(env == nullptr || *env == '\0') << "test needs NESS_NN_PROFILE unset";
  const auto dir = test::ScratchDir();
  auto rt = host::Runtime::Create(DeviceOptions{}, dir.string());
  const NnProfile native = NnTiles::ForDevice(*rt).profile;
  NnTiles tuned = NnTiles::ForProfile(native);
  tuned.conv_owb = 6;
  tuned.gpu_kc = 2;
  host::nn::StoreTunedTiles(host::nn::TunedTilesPath(dir.string()), rt->info(), tuned);
  NnTiles got = NnTiles::ForDevice(*rt);
  EXPECT_EQ(got.conv_owb, 6);
  EXPECT_EQ(got.gpu_kc, 2);
  // Forcing the other profile ignores tiles tuned for this one.
  const NnProfile other = native == NnProfile::kCpu ? NnProfile::kGpu : NnProfile::kCpu;
  got = NnTiles::ForDevice(*rt, host::nn::NnProfileName(other));
  EXPECT_EQ(got.profile, other);
  EXPECT_EQ(got.conv_owb, NnTiles().conv_owb);
  // A runtime without disk cache reads nothing.
  EXPECT_EQ(NnTiles::ForDevice(test::TestRuntime()).conv_owb, NnTiles().conv_owb);
}

TEST(TuneSearch, FindsValidTilesOnATinyProblem) {
  host::nn::TuneSearchOptions options;
  options.width = 20;
  options.height = 8;
  options.repeats = 1;
  const auto result = host::nn::TuneConvTiles(test::TestRuntime(), options);
  std::string error;
  EXPECT_TRUE(result.best.Check(&error)) << error;
  EXPECT_EQ(result.best.profile, NnProfile::kCpu);
  EXPECT_GE(result.candidates, 20);
  EXPECT_EQ(result.rejected, 0);
  EXPECT_GT(result.default_ms, 0);
  EXPECT_LE(result.best_ms, result.default_ms);
  EXPECT_EQ(result.log.size(), size_t(result.candidates) + 2);
  options.width = 2;
  EXPECT_THROW(host::nn::TuneConvTiles(test::TestRuntime(), options), InvalidArgument);
}

}  // namespace
}  // namespace ness
