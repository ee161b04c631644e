// SPDX-License-Identifier: MIT
// Shards of an image collection (ness/shard.hpp): the hash is FNV-1a 64 of the name (pinned
// values, so that a change of the function, which would break merging older shards, fails
// here), shards are disjoint and cover the collection whatever the order, "K/N" parsing and
// its errors, the shard output names and back; per-image writers of one folder lock per shard.
#include "ness/shard.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <random>
#include <set>

#include "ness/error.hpp"
#include "ness/feature_io.hpp"

#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

TEST(ShardTest, HashIsFnv1a64OfTheName) {
  // The published FNV-1a 64 test vectors, and names as they appear in outputs.
  EXPECT_EQ(ShardHash(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(ShardHash("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(ShardHash("foobar"), 0x85944171f73967e8ULL);
  EXPECT_EQ(ShardHash("a.jpg"), 0x4c079bb53aa9b7c1ULL);
  EXPECT_EQ(ShardHash("sub/B.JPG"), 0x72454bb7b16c4959ULL);
  EXPECT_EQ(ShardOf("a.jpg", 3), 2);
  EXPECT_EQ(ShardOf("sub/B.JPG", 3), 0);
  EXPECT_EQ(ShardOf("sub/noise.ppm", 3), 1);
  EXPECT_EQ(ShardOf("anything", 1), 0);
  EXPECT_THROW(ShardOf("a", 0), InvalidArgument);
}

TEST(ShardTest, ShardsAreDisjointAndCoverEveryImageInAnyOrder) {
  std::vector<ImageEntry> images;
  for (int i = 0; i < 200; ++i) {
    images.push_back({"/data/" + std::to_string(i) + ".jpg", "seq/" + std::to_string(i) + ".jpg"});
  }
  images.push_back({"/data/missing.jpg", "", "no such file"});  // an error entry without a name
  std::vector<ImageEntry> shuffled = images;
  std::mt19937 rng(test::TestSeed());
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  const int n = 7;
  std::multiset<std::string> seen;
  for (int k = 0; k < n; ++k) {
    const auto part = SelectShard(images, {k, n});
    const auto part_shuffled = SelectShard(shuffled, {k, n});
    EXPECT_FALSE(part.empty()) << "shard " << k << " of 200 images is empty";
    std::set<std::string> a, b;
    for (const auto& e : part) a.insert(e.path);
    for (const auto& e : part_shuffled) b.insert(e.path);
    EXPECT_EQ(a, b) << "shard " << k << " depends on the listing order";
    for (const auto& e : part) {
      seen.insert(e.path);
      EXPECT_EQ(ShardOf(e.name.empty() ? e.path : e.name, n), k);
    }
  }
  EXPECT_EQ(seen.size(), images.size());
  EXPECT_EQ(std::set<std::string>(seen.begin(), seen.end()).size(), images.size()) << "overlap";
  EXPECT_EQ(SelectShard(images, {0, 1}).size(), images.size());
  EXPECT_THROW(SelectShard(images, {3, 3}), InvalidArgument);
}

TEST(ShardTest, ParseShardAcceptsKOfNAndNamesTheOptionOnErrors) {
  const ShardSpec s = ParseShard("1/3");
  EXPECT_EQ(s.index, 1);
  EXPECT_EQ(s.count, 3);
  EXPECT_EQ(ToString(s), "1/3");
  EXPECT_TRUE(s.sharded());
  EXPECT_FALSE(ParseShard("0/1").sharded());
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"3/3", "K must be in [0, N - 1] = [0, 2]"},
      {"5/3", "K must be in [0, N - 1]"},
      {"0/0", "N must be in [1, 1000000]"},
      {"-1/3", "decimal integers"},
      {"1/-3", "decimal integers"},
      {"1", "expected K/N"},
      {"", "expected K/N"},
      {"a/b", "decimal integers"},
      {"1/3/4", "decimal integers"},
      {" 1/3", "decimal integers"},
      {"1/99999999", "decimal integers"},
  };
  for (const auto& [text, reason] : bad) {
    const std::string m = test::ErrorOf<InvalidArgument>([&] { ParseShard(text, "--shard"); });
    EXPECT_THAT(m, HasSubstr("--shard = '" + text + "': ")) << text;
    EXPECT_THAT(m, HasSubstr(reason)) << text;
  }
  test::ExpectCheckFails(ShardSpec{3, 3}, "index");
  test::ExpectCheckFails(ShardSpec{0, 0}, "count");
  test::ExpectCheckFails(ShardSpec{-1, 2}, "index");
}

TEST(ShardTest, OutputNamesCarryTheShardAndBack) {
  EXPECT_EQ(ShardedOutputPath("features.h5", {1, 3}), "features.1-of-3.h5");
  EXPECT_EQ(ShardedOutputPath("out/run.v2.h5", {0, 12}), "out/run.v2.0-of-12.h5");
  EXPECT_EQ(ShardedOutputPath("out/feats", {2, 3}), "out/feats.2-of-3");
  EXPECT_EQ(ShardedOutputPath("features.h5", {0, 1}), "features.h5");
  EXPECT_EQ(ShardedOutputPath("out/", {1, 3}), "out/");
  for (const std::string path : {"features.1-of-3.h5", "out/run.v2.1-of-3.h5", "feats.1-of-3"}) {
    const auto s = ShardFromPath(path);
    ASSERT_TRUE(s.has_value()) << path;
    EXPECT_EQ(ToString(*s), "1/3") << path;
  }
  for (const std::string path : {"features.h5",
                                 "f.3-of-3.h5",
                                 "f.x-of-3.h5",
                                 "f.1-of-.h5",
                                 "1-of-3.h5",
                                 "f.-of-3.h5",
                                 "f.1-of-0"}) {
    EXPECT_FALSE(ShardFromPath(path).has_value()) << path;
  }
}

TEST(ShardTest, PerImageWritersOfOneFolderLockPerShard) {
  const fs::path dir = test::ScratchDir();
  FeatureWriterOptions options;
  options.format = FeatureFormat::kNpz;
  options.output = (dir / "npz").string();
  options.shard = {0, 2};
  auto first = FeatureWriter::Create(options);
  EXPECT_TRUE(fs::exists(options.output + ".0-of-2.lock"));
  options.shard = {1, 2};
  auto second = FeatureWriter::Create(options);  // the other shard runs beside it
  EXPECT_TRUE(fs::exists(options.output + ".1-of-2.lock"));
  EXPECT_THAT(test::ErrorOf<IoError>([&] { FeatureWriter::Create(options); }),
              HasSubstr("is being written by another process"));
  options.shard = {2, 2};
  EXPECT_THAT(test::ErrorOf<InvalidArgument>([&] { FeatureWriter::Create(options); }),
              HasSubstr("FeatureWriterOptions::shard"));
}

TEST(ShardTest, APerImageShardRemovesOnlyItsOwnStaleFiles) {
  const fs::path dir = test::ScratchDir();
  const pid_t child = ::fork();  // a process that has ended: its temporary files are stale
  if (child == 0) ::_exit(0);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  const std::string tmp = ".tmp." + std::to_string(child) + ".0";
  ASSERT_EQ(ShardOf("a.jpg", 3), 2);
  ASSERT_EQ(ShardOf("sub/B.JPG", 3), 0);
  ASSERT_EQ(ShardOf("sub/noise.ppm", 3), 1);
  const fs::path npz = dir / "npz";
  for (const std::string name : {"a.jpg", "sub/B.JPG", "sub/noise.ppm"}) {
    test::WriteFile(npz / (name + ".npz" + tmp), "x");
  }
  FeatureWriterOptions options;
  options.format = FeatureFormat::kNpz;
  options.output = npz.string();
  options.shard = {0, 3};
  // Shards 1 and 2 may be running on other machines, where that PID means another process.
  EXPECT_EQ(FeatureWriter::Create(options)->stale_files_removed(),
            std::vector<std::string>{(npz / "sub" / ("B.JPG.npz" + tmp)).string()});
  EXPECT_TRUE(fs::exists(npz / ("a.jpg.npz" + tmp)));
  EXPECT_TRUE(fs::exists(npz / "sub" / ("noise.ppm.npz" + tmp)));
  options.shard = {};  // unsharded: the folder is its own, every stale file goes
  EXPECT_EQ(FeatureWriter::Create(options)->stale_files_removed().size(), 2u);
  EXPECT_FALSE(fs::exists(npz / ("a.jpg.npz" + tmp)));
}

}  // namespace
}  // namespace ness
