// SPDX-License-Identifier: MIT
// MergeFeatureFiles (ness/feature_merge.hpp): three shards written by the hdf5 writer merge into
// the file one writer of every image makes (arrays, names, settings); inputs of other settings,
// an image in two inputs or nested in another's group, shards of other splits, a shard given
// twice, missing shards, images in the wrong shard and a shard still being written are refused;
// the output is never an input and is replaced only by a complete merge; missing, non-HDF5,
// settings-less and damaged inputs (one that crashes libhdf5's H5Ocopy among them) are errors
// naming the file.
#include "ness/feature_merge.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <random>

#include "ness/error.hpp"
#include "ness/feature_io.hpp"
#include "ness/shard.hpp"

#include "libness/src/io/hdf5_handle.hpp"
#include "libness/src/io/hdf5_util.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using Settings = std::map<std::string, std::string>;

const Settings kSettings = {{"detector", "shi-tomasi"}, {"num_keypoints", "16"}};

ImageFeatures Features(const std::string& name) {
  std::mt19937 rng(static_cast<uint32_t>(ShardHash(name)));
  std::uniform_real_distribution<float> u(0.f, 1.f);
  ImageFeatures f;
  f.name = name;
  f.width = 64;
  f.height = 48;
  for (int i = 0; i < 5 + static_cast<int>(name.size()); ++i) {
    Keypoint k;
    k.x = 64 * u(rng);
    k.y = 48 * u(rng);
    k.score = u(rng);
    k.base_score = u(rng);
    f.keypoints.push_back(k);
  }
  f.descriptors.create(static_cast<int>(f.keypoints.size()), 8, CV_32F);
  for (int r = 0; r < f.descriptors.rows; ++r)
    for (int c = 0; c < 8; ++c) f.descriptors.at<float>(r, c) = u(rng);
  f.descriptor_kind = "sift";
  return f;
}

// An hdf5 output of `names` made as `ness extract` makes it (with `shard`: its settings name it).
void WriteFile(const fs::path& path,
               const std::vector<std::string>& names,
               Settings settings = kSettings,
               const ShardSpec& shard = {}) {
  FeatureWriterOptions options;
  options.output = path.string();
  if (shard.sharded()) settings["shard"] = ToString(shard);
  options.attributes = settings;
  auto writer = FeatureWriter::Create(options);
  for (const auto& name : names) writer->Write(Features(name));
  writer->Commit();
}

const std::vector<std::string> kNames = {
    "a.jpg", "b.jpg", "seq/c.png", "seq/d.png", "sub/B.JPG", "sub/noise.ppm", "x/y/z.jpg", "e.jpg"};

// The three shard files of kNames, "<dir>/f.K-of-3.h5".
std::vector<std::string> WriteShards(const fs::path& dir, Settings settings = kSettings) {
  std::vector<std::string> paths;
  for (int k = 0; k < 3; ++k) {
    std::vector<std::string> mine;
    for (const auto& name : kNames) {
      if (ShardOf(name, 3) == k) mine.push_back(name);
    }
    EXPECT_FALSE(mine.empty()) << "shard " << k << " of the test names is empty";
    const ShardSpec shard{k, 3};
    paths.push_back(ShardedOutputPath((dir / "f.h5").string(), shard));
    WriteFile(paths.back(), mine, settings, shard);
  }
  return paths;
}

// Every dataset of every image group, as bytes, and the root attributes.
struct Content {
  std::map<std::string, std::string> datasets;  // "a.jpg/keypoints" -> raw bytes
  std::map<std::string, std::string> attributes;
};

herr_t CollectDataset(hid_t loc, const char* name, const H5O_info_t* info, void* data) {
  if (info->type != H5O_TYPE_DATASET) return 0;
  const io::Hdf5Handle set(H5Dopen2(loc, name, H5P_DEFAULT));
  const io::Hdf5Handle type(H5Dget_type(set.get()));
  const io::Hdf5Handle space(H5Dget_space(set.get()));
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  std::string bytes(static_cast<size_t>(n) * H5Tget_size(type.get()), '\0');
  if (n > 0) H5Dread(set.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data());
  hsize_t dims[8] = {0};
  const int rank = H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  std::string shape;
  for (int i = 0; i < rank; ++i) shape += std::to_string(dims[i]) + "x";
  (*static_cast<std::map<std::string, std::string>*>(data))[name] = shape + ":" + bytes;
  return 0;
}

Content Read(const fs::path& path) {
  Content c;
  const io::Hdf5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  EXPECT_TRUE(file.valid()) << path;
  if (!file.valid()) return c;
  H5Ovisit(file.get(), H5_INDEX_NAME, H5_ITER_NATIVE, CollectDataset, &c.datasets);
  const auto keys = io::ReadStringAttribute(file.get(), "ness_settings");
  c.attributes["ness_settings"] = keys.value_or("(none)");
  for (const std::string key : {"detector", "num_keypoints", "shard", "keypoint_convention"}) {
    c.attributes[key] = io::ReadStringAttribute(file.get(), key).value_or("(none)");
  }
  return c;
}

FeatureMergeSummary Merge(const std::vector<std::string>& inputs,
                          const fs::path& output,
                          bool allow_missing = false) {
  FeatureMergeOptions options;
  options.inputs = inputs;
  options.output = output.string();
  options.allow_missing_shards = allow_missing;
  return MergeFeatureFiles(options);
}

std::string MergeError(const std::vector<std::string>& inputs, const fs::path& output) {
  return test::ErrorOf([&] { Merge(inputs, output); });
}

// Files in `dir` whose name holds ".tmp." (working files left behind).
int TempFiles(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().filename().string().find(".tmp.") != std::string::npos) ++n;
  }
  return n;
}

TEST(FeatureMergeTest, ThreeShardsMergeIntoTheUnshardedFile) {
  const fs::path dir = test::ScratchDir();
  WriteFile(dir / "whole.h5", kNames);
  const auto shards = WriteShards(dir);
  std::vector<std::string> progress;
  FeatureMergeOptions options;
  options.inputs = {shards[2], shards[0], shards[1]};  // any order
  options.output = (dir / "merged.h5").string();
  const FeatureMergeSummary s =
      MergeFeatureFiles(options, [&](const std::string& line) { progress.push_back(line); });
  EXPECT_EQ(s.images, static_cast<long long>(kNames.size()));
  EXPECT_EQ(s.inputs, 3);
  EXPECT_EQ(s.shard_count, 3);
  EXPECT_TRUE(s.missing_shards.empty());
  EXPECT_EQ(s.settings, kSettings);
  ASSERT_EQ(progress.size(), 3u);
  EXPECT_THAT(progress[0], HasSubstr(shards[2] + ": "));
  EXPECT_THAT(progress[0], HasSubstr("shard 2/3"));

  const Content whole = Read(dir / "whole.h5");
  const Content merged = Read(dir / "merged.h5");
  EXPECT_EQ(whole.datasets.size(), kNames.size() * 5);  // keypoints, scores, ... per image
  EXPECT_EQ(merged.datasets, whole.datasets);
  EXPECT_EQ(merged.attributes, whole.attributes);  // settings without the shard
  EXPECT_EQ(merged.attributes.at("shard"), "(none)");
  EXPECT_EQ(Read(shards[0]).attributes.at("shard"), "0/3");
  EXPECT_EQ(TempFiles(dir), 0);
  EXPECT_FALSE(fs::exists(dir / "merged.h5.lock"));

  // The merged file resumes as the unsharded run's output would.
  FeatureWriterOptions resume;
  resume.output = (dir / "merged.h5").string();
  resume.resume = true;
  resume.attributes = kSettings;
  auto writer = FeatureWriter::Create(resume);
  for (const auto& name : kNames) EXPECT_TRUE(writer->Contains(name)) << name;
}

TEST(FeatureMergeTest, InputsOfOtherSettingsAreRefused) {
  const fs::path dir = test::ScratchDir();
  const auto shards = WriteShards(dir);
  Settings other = kSettings;
  other["num_keypoints"] = "32";
  const fs::path odd = dir / "odd" / "f.1-of-3.h5";
  fs::create_directories(odd.parent_path());
  WriteFile(odd, {}, other, {1, 3});
  const std::string m = MergeError({shards[0], odd.string(), shards[2]}, dir / "m.h5");
  EXPECT_THAT(m, HasSubstr("made with different settings"));
  EXPECT_THAT(m, HasSubstr(shards[0] + " vs " + odd.string() + ": num_keypoints = 16 vs 32"));
  Settings fewer = kSettings;
  fewer.erase("num_keypoints");
  WriteFile(odd, {}, fewer, {1, 3});
  EXPECT_THAT(MergeError({shards[0], odd.string(), shards[2]}, dir / "m.h5"),
              HasSubstr("num_keypoints = 16 vs (none)"));
  EXPECT_FALSE(fs::exists(dir / "m.h5"));
  EXPECT_EQ(TempFiles(dir), 0);
}

TEST(FeatureMergeTest, DuplicateAndNestedNamesAreRefused) {
  const fs::path dir = test::ScratchDir();
  WriteFile(dir / "one.h5", {"a.jpg", "b.jpg", "c.jpg"});
  WriteFile(dir / "two.h5", {"b.jpg", "c.jpg", "d.jpg"});
  const std::string m =
      MergeError({(dir / "one.h5").string(), (dir / "two.h5").string()}, dir / "m.h5");
  EXPECT_THAT(m, HasSubstr("2 image name(s) in more than one input"));
  EXPECT_THAT(m,
              HasSubstr("image 'b.jpg' is in both " + (dir / "one.h5").string() + " and " +
                        (dir / "two.h5").string()));
  EXPECT_THAT(m, HasSubstr("image 'c.jpg' is in both"));
  WriteFile(dir / "nested.h5", {"a.jpg/x.jpg"});
  EXPECT_THAT(MergeError({(dir / "one.h5").string(), (dir / "nested.h5").string()}, dir / "m.h5"),
              HasSubstr("image 'a.jpg/x.jpg' (" + (dir / "nested.h5").string() +
                        ") would be a group inside image 'a.jpg'"));
  EXPECT_FALSE(fs::exists(dir / "m.h5"));
  // Disjoint unsharded outputs of one setting merge.
  WriteFile(dir / "three.h5", {"e.jpg"});
  EXPECT_EQ(Merge({(dir / "one.h5").string(), (dir / "three.h5").string()}, dir / "m.h5").images,
            4);
}

TEST(FeatureMergeTest, TheOutputIsNeverAnInput) {
  const fs::path dir = test::ScratchDir();
  const auto shards = WriteShards(dir);
  const std::string before = test::ReadFile(shards[1]);
  EXPECT_THAT(MergeError(shards, shards[1]),
              HasSubstr("the output " + shards[1] + " is the input " + shards[1]));
  // The same file by another name: a relative path, a symbolic link, a hard link.
  const fs::path cwd = fs::current_path();
  fs::current_path(dir);
  EXPECT_THAT(MergeError(shards, "./f.1-of-3.h5"), HasSubstr("is the input " + shards[1]));
  fs::current_path(cwd);
  fs::create_symlink(shards[1], dir / "link.h5");
  EXPECT_THAT(MergeError(shards, dir / "link.h5"), HasSubstr("is the input"));
  fs::create_hard_link(shards[1], dir / "hard.h5");
  EXPECT_THAT(MergeError(shards, dir / "hard.h5"), HasSubstr("is the input"));
  EXPECT_EQ(test::ReadFile(shards[1]), before);
  EXPECT_THAT(MergeError({shards[0], shards[0]}, dir / "m.h5"), HasSubstr("given twice"));
  EXPECT_THAT(MergeError({}, dir / "m.h5"), HasSubstr("at least one input"));
}

TEST(FeatureMergeTest, ShardsMustBeOneCompleteSplit) {
  const fs::path dir = test::ScratchDir();
  const auto shards = WriteShards(dir);
  const std::string m = MergeError({shards[0], shards[2]}, dir / "m.h5");
  EXPECT_THAT(m, HasSubstr("1 of the 3 shards are not among the inputs (K = 1 of N = 3)"));
  EXPECT_THAT(m, HasSubstr("--allow-missing"));
  EXPECT_FALSE(fs::exists(dir / "m.h5"));
  const FeatureMergeSummary s = Merge({shards[0], shards[2]}, dir / "m.h5", true);
  EXPECT_EQ(s.missing_shards, std::vector<int>{1});
  EXPECT_EQ(
      s.images,
      static_cast<long long>(Read(shards[0]).datasets.size() + Read(shards[2]).datasets.size()) /
          5);

  // A shard of another split; the same shard twice (a copy under another name).
  const fs::path other = dir / "g.0-of-4.h5";
  WriteFile(other, {}, kSettings, {0, 4});
  EXPECT_THAT(MergeError({shards[0], other.string()}, dir / "m.h5"),
              HasSubstr("shards of different splits: " + shards[0] + " is shard 0/3, " +
                        other.string() + " is shard 0/4"));
  fs::create_directories(dir / "copy");
  fs::copy_file(shards[1], dir / "copy" / "f.1-of-3.h5");
  EXPECT_THAT(
      MergeError({shards[0], shards[1], (dir / "copy" / "f.1-of-3.h5").string()}, dir / "m.h5"),
      HasSubstr("shard 1/3 is given twice: " + shards[1]));

  // The shard of a file without a recorded one comes from its name.
  WriteFile(dir / "h.1-of-2.h5", {"a.jpg", "b.jpg"});  // b.jpg hashes to shard 0 of 2
  ASSERT_EQ(ShardOf("a.jpg", 2), 1);
  ASSERT_EQ(ShardOf("b.jpg", 2), 0);
  const std::string wrong = MergeError({(dir / "h.1-of-2.h5").string()}, dir / "m.h5");
  EXPECT_THAT(wrong,
              HasSubstr("image 'b.jpg' in " + (dir / "h.1-of-2.h5").string() +
                        " (shard 1/2) hashes to shard 0"));
  EXPECT_THAT(wrong, Not(HasSubstr("'a.jpg'")));
  // A recorded shard that its file name contradicts.
  fs::copy_file(shards[0], dir / "r.2-of-3.h5");
  test::ExpectIoErrorWith(
      [&] { Merge({(dir / "r.2-of-3.h5").string()}, dir / "m.h5"); },
      {(dir / "r.2-of-3.h5").string(), "its name says shard 2/3", "records shard 0/3"});
}

TEST(FeatureMergeTest, AShardStillBeingWrittenIsRefused) {
  const fs::path dir = test::ScratchDir();
  const auto shards = WriteShards(dir);
  FeatureWriterOptions options;
  options.output = shards[1];
  options.resume = true;
  options.attributes = kSettings;
  options.attributes["shard"] = "1/3";
  {
    auto running = FeatureWriter::Create(options);  // holds "<shard>.lock"
    test::ExpectIoErrorWith([&] { Merge(shards, dir / "m.h5"); },
                            {shards[1] + " is being written by another process (pid " +
                                 std::to_string(::getpid()) + ", lock file " + shards[1] + ".lock)",
                             "has finished"});
    EXPECT_FALSE(fs::exists(dir / "m.h5"));
  }
  EXPECT_EQ(Merge(shards, dir / "m.h5").images, static_cast<long long>(kNames.size()));
  EXPECT_FALSE(fs::exists(shards[1] + ".lock")) << "the probe left a lock file";
}

TEST(FeatureMergeTest, BadInputsAreErrorsNamingTheFile) {
  const fs::path dir = test::ScratchDir();
  const auto shards = WriteShards(dir);
  // An existing output stays as it was when the merge fails.
  test::WriteFile(dir / "m.h5", "previous");
  auto expect = [&](const std::string& bad, const std::string& reason) {
    test::ExpectIoErrorWith(
        [&] {
          Merge({shards[0], bad, shards[2]}, dir / "m.h5");
        },
        {bad + ": ", reason});
    EXPECT_EQ(test::ReadFile(dir / "m.h5"), "previous");
    EXPECT_EQ(TempFiles(dir), 0);
  };
  expect((dir / "absent.h5").string(), "no such file");
  expect(dir.string(), "is a directory");
  test::WriteFile(dir / "text.h5", "not hdf5");
  expect((dir / "text.h5").string(), "not an HDF5 file");
  {
    // An HDF5 file that ness extract did not write: no settings.
    const io::Hdf5Handle f(
        H5Fcreate((dir / "bare.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT));
  }
  expect((dir / "bare.h5").string(), "records no settings");
  // A file libhdf5 crashes on (tests/extract/data/libhdf5_crash.h5): an error, this process
  // lives on.
  fs::copy_file(test::SourceDir() + "/tests/extract/data/libhdf5_crash.h5", dir / "crash.h5");
  const std::string m = test::ErrorOf<IoError>([&] {
    Merge({shards[0], (dir / "crash.h5").string()}, dir / "m.h5");
  });
  EXPECT_THAT(m, HasSubstr((dir / "crash.h5").string() + ": "));
  EXPECT_EQ(test::ReadFile(dir / "m.h5"), "previous");
  // A shard whose image groups libhdf5 1.10 crashes on when it copies them (H5Ocopy, in
  // H5T_close_real under H5O_copy_header_map; a shard of this test with bytes changed at random,
  // tests/extract/data/libhdf5_copy_crash.h5): its listing and settings read fine, the trial
  // copy in the child process crashes, so the merge never makes that copy itself.
  fs::copy_file(test::SourceDir() + "/tests/extract/data/libhdf5_copy_crash.h5",
                dir / "copy_crash.0-of-3.h5");
  test::ExpectIoErrorWith(
      [&] { Merge({(dir / "copy_crash.0-of-3.h5").string()}, dir / "m.h5", true); },
      {(dir / "copy_crash.0-of-3.h5").string() +
           ": ness merge: damaged file: the reader crashed on it (signal 11",
       "Segmentation fault"});
  EXPECT_EQ(test::ReadFile(dir / "m.h5"), "previous");
  EXPECT_EQ(TempFiles(dir), 0);
  // A complete merge replaces it.
  EXPECT_EQ(Merge(shards, dir / "m.h5").images, static_cast<long long>(kNames.size()));
  EXPECT_EQ(Read(dir / "m.h5").datasets.size(), kNames.size() * 5);
}

}  // namespace
}  // namespace ness
