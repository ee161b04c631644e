// SPDX-License-Identifier: MIT
// host/launch/nn/nn_tuning.hpp: the tuned-tiles JSON store (round trip, several devices, bad
// files ignored), NnTiles::ForDevice reading it next to the program cache (and $NESS_NN_WINO_M
// over it), the per-ISA defaults, the automatic first-use tune, and a tiny search (full and
// bit-exact).
#include "host/launch/nn/nn_tuning.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "ness/error.hpp"
#include "ness/progress.hpp"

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
  const NnProfile native = host::nn::NnProfileForDevice(rt->info());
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
  const auto isa = host::nn::NnIsaForDevice(rt->info());
  EXPECT_EQ(got.profile, other);
  EXPECT_EQ(got.conv_owb, NnTiles::ForProfile(other, isa).conv_owb);
  // A runtime without disk cache reads nothing (and does not tune).
  const NnTiles plain = NnTiles::ForDevice(test::TestRuntime());
  EXPECT_EQ(plain.conv_owb, NnTiles::ForProfile(native, isa).conv_owb);
  EXPECT_EQ(plain.wino_tiles, NnTiles::ForProfile(native, isa).wino_tiles);
}

TEST(NnIsa, ComesFromTheNativeVectorWidthOrTheEnvironment) {
  using host::nn::NnIsa;
  const char* env = std::getenv("NESS_NN_ISA");
  ASSERT_TRUE(env == nullptr || *env == '\0') << "test needs NESS_NN_ISA unset";
  DeviceInfo d = FakeDevice("A");
  const std::pair<int, NnIsa> cases[] = {
      {16, NnIsa::kAvx512}, {8, NnIsa::kAvx2}, {4, NnIsa::kGeneric}, {0, NnIsa::kGeneric}};
  for (const auto& [width, isa] : cases) {
    d.native_float_width = width;
    EXPECT_EQ(host::nn::NnIsaForDevice(d), isa) << width;
  }
  ::setenv("NESS_NN_ISA", "AVX2", 1);
  EXPECT_EQ(host::nn::NnIsaForDevice(d), NnIsa::kAvx2);
  ::setenv("NESS_NN_ISA", "sse9", 1);
  EXPECT_THROW(host::nn::NnIsaForDevice(d), InvalidArgument);
  ::unsetenv("NESS_NN_ISA");
  // The device itself reports a width (PoCL does).
  EXPECT_GT(test::TestRuntime().info().native_float_width, 0);
}

TEST(NnIsa, EveryClassHasValidDefaultsOfItsOwn) {
  using host::nn::NnIsa;
  std::string error;
  for (NnIsa isa : {NnIsa::kGeneric, NnIsa::kAvx2, NnIsa::kAvx512}) {
    EXPECT_TRUE(NnTiles::ForProfile(NnProfile::kCpu, isa).Check(&error)) << error;
    NnIsa parsed;
    ASSERT_TRUE(host::nn::ParseNnIsa(host::nn::NnIsaName(isa), &parsed));
    EXPECT_EQ(parsed, isa);
  }
  EXPECT_EQ(NnTiles::ForProfile(NnProfile::kCpu, NnIsa::kAvx512).wino_tiles, NnTiles().wino_tiles);
  EXPECT_NE(NnTiles::ForProfile(NnProfile::kCpu, NnIsa::kAvx2).wino_tiles, NnTiles().wino_tiles);
  EXPECT_NE(NnTiles::ForProfile(NnProfile::kCpu, NnIsa::kGeneric).conv_owb, NnTiles().conv_owb);
  // Inference forwards by F(4x4, 3x3) where it was measured faster, training passes by F(2x2, 3x3)
  // everywhere (docs/engine.md section 3).
  EXPECT_EQ(NnTiles::ForProfile(NnProfile::kCpu, NnIsa::kAvx512).wino_m, 4);
  EXPECT_EQ(NnTiles::ForProfile(NnProfile::kCpu, NnIsa::kAvx2).wino_m, 4);
  EXPECT_EQ(NnTiles::ForProfile(NnProfile::kCpu, NnIsa::kGeneric).wino_m, 2);
  for (NnIsa isa : {NnIsa::kGeneric, NnIsa::kAvx2, NnIsa::kAvx512})
    EXPECT_EQ(NnTiles::ForProfile(NnProfile::kCpu, isa).wino_train_m, 2);
}

TEST(TuneSearch, BitExactRejectsTilesThatChangeTheArithmetic) {
  // Winograd on the 16-channel layer (wino_min_channels 0) rounds differently from the direct
  // kernel: within the tolerance of the full search, refused by the bit-exact one.
  host::nn::TuneSearchOptions options;
  options.width = 20;
  options.height = 8;
  options.repeats = 1;
  auto refused = [&](const host::nn::TuneSearchResult& r) {
    for (const std::string& line : r.log)
      if (line.find("wino_min_channels=0") != std::string::npos &&
          line.find("rejected") != std::string::npos)
        return true;
    return false;
  };
  // The other Winograd output tile rounds differently too: the full search times it, the
  // bit-exact one does not even build it.
  const std::string other_tile = NnTiles().wino_m == 4 ? "wino_m=2 " : "wino_m=4 ";
  auto listed = [&](const host::nn::TuneSearchResult& r) {
    for (const std::string& line : r.log)
      if (line.find(other_tile) != std::string::npos) return true;
    return false;
  };
  const auto full = host::nn::TuneConvTiles(test::TestRuntime(), options);
  EXPECT_FALSE(refused(full));
  EXPECT_TRUE(listed(full));
  options.bit_exact = true;
  const auto exact = host::nn::TuneConvTiles(test::TestRuntime(), options);
  EXPECT_TRUE(refused(exact));
  EXPECT_FALSE(listed(exact));
  EXPECT_EQ(exact.best.wino_min_channels, NnTiles().wino_min_channels);
  EXPECT_EQ(exact.best.wino_m, NnTiles().wino_m);
}

TEST(TunedTiles, TheWinogradTileOverrideWinsOverTheFile) {
  const char* env = std::getenv("NESS_NN_PROFILE");
  ASSERT_TRUE(env == nullptr || *env == '\0') << "test needs NESS_NN_PROFILE unset";
  const auto dir = test::ScratchDir();
  const std::string path = host::nn::TunedTilesPath(dir.string());
  auto rt = host::Runtime::Create(DeviceOptions{}, dir.string());
  const NnProfile native = host::nn::NnProfileForDevice(rt->info());
  const NnTiles defaults = NnTiles::ForProfile(native, host::nn::NnIsaForDevice(rt->info()));
  // Stored tiles (so no automatic tune) with F(4x4), overridden both ways; the file keeps its
  // value.
  NnTiles tuned = defaults;
  tuned.wino_m = 4;
  tuned.wino_train_m = 4;
  tuned.conv_owb = 6;
  host::nn::StoreTunedTiles(path, rt->info(), tuned);
  ::setenv("NESS_NN_WINO_M", "2", 1);
  EXPECT_EQ(NnTiles::ForDevice(*rt).wino_m, 2);
  EXPECT_EQ(NnTiles::ForDevice(*rt).wino_train_m, 2);
  EXPECT_EQ(NnTiles::ForDevice(*rt).conv_owb, 6);
  ::setenv("NESS_NN_WINO_M", "4", 1);
  EXPECT_EQ(NnTiles::ForDevice(*rt).wino_m, 4);
  ::unsetenv("NESS_NN_WINO_M");
  EXPECT_EQ(NnTiles::ForDevice(*rt).wino_m, 4);
  NnTiles stored;
  ASSERT_TRUE(host::nn::LoadTunedTiles(path, rt->info(), &stored));
  EXPECT_EQ(stored.wino_m, 4);
  // An entry written before wino_m existed keeps the class default.
  std::ofstream(path) << R"({"format": "ness-nn-tiles-v1", "devices": {")"
                      << host::nn::TunedTilesKey(rt->info()) << R"(": {"profile": ")"
                      << host::nn::NnProfileName(native) << R"(", "conv_owb": 12}}})";
  ASSERT_TRUE(host::nn::LoadTunedTiles(path, rt->info(), &stored));
  EXPECT_EQ(stored.conv_owb, 12);
  EXPECT_EQ(stored.wino_m, defaults.wino_m);
}

TEST(AutoTune, RunsOnceOnFirstUseStoresItsWinnersAndCanBeTurnedOff) {
  const char* env = std::getenv("NESS_NN_PROFILE");
  ASSERT_TRUE(env == nullptr || *env == '\0') << "test needs NESS_NN_PROFILE unset";
  const char* wino_env = std::getenv("NESS_NN_WINO_M");
  ASSERT_TRUE(wino_env == nullptr || *wino_env == '\0') << "test needs NESS_NN_WINO_M unset";
  std::vector<std::string> warnings;
  SetWarningHandler([&](const std::string& line) { warnings.push_back(line); });
  const auto dir = test::ScratchDir();
  const std::string path = host::nn::TunedTilesPath(dir.string());
  auto rt = host::Runtime::Create(DeviceOptions{}, dir.string());
  ::setenv("NESS_TUNE", "off", 1);
  const NnTiles off = NnTiles::ForDevice(*rt);
  ::unsetenv("NESS_TUNE");
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_EQ(off.wino_tiles,
            NnTiles::ForProfile(off.profile, host::nn::NnIsaForDevice(rt->info())).wino_tiles);

  // $NESS_NN_WINO_M (here the class's other tile) applies after the tune and never reaches
  // the file.
  const int other_m = off.wino_m == 4 ? 2 : 4;
  ::setenv("NESS_NN_WINO_M", std::to_string(other_m).c_str(), 1);
  NnTiles first = NnTiles::ForDevice(*rt);
  ::unsetenv("NESS_NN_WINO_M");
  EXPECT_EQ(first.wino_m, other_m);
  ASSERT_TRUE(std::filesystem::exists(path));
  std::ifstream in(path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"source\": \"auto\""), std::string::npos) << text;
  NnTiles stored;
  ASSERT_TRUE(host::nn::LoadTunedTiles(path, rt->info(), &stored));
  EXPECT_EQ(stored.wino_m, off.wino_m);
  first.wino_m = stored.wino_m;
  EXPECT_EQ(host::nn::SearchedTileValues(stored), host::nn::SearchedTileValues(first));
  const auto tuning_notices = [&] {
    return std::count_if(warnings.begin(), warnings.end(), [](const std::string& w) {
      return w.find("tuning the U-Net kernels") != std::string::npos;
    });
  };
  EXPECT_EQ(tuning_notices(), 1);
  // Later contexts read the stored tiles: no second tune.
  const NnTiles again = NnTiles::ForDevice(*rt);
  EXPECT_EQ(host::nn::SearchedTileValues(again), host::nn::SearchedTileValues(first));
  EXPECT_EQ(tuning_notices(), 1);
  SetWarningHandler({});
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
