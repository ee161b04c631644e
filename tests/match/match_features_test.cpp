// SPDX-License-Identifier: MIT
// ness::MatchFeatures and its pair lists (ness/match_features.hpp) on synthetic features
// written with the hdf5 FeatureWriter: hloc's pair key, the pairs file and its errors, the
// exhaustive / sequential generators, option checks, a known answer (image 1 holds image 0's
// descriptors permuted), hloc's dtypes read back with the HDF5 C API, repeated pairs, thread
// independence, checkpoints and resume.
#include "ness/match_features.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hdf5.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "ness/error.hpp"
#include "ness/feature_io.hpp"

#include "libness/src/io/hdf5_handle.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// `n` keypoints with random unit-norm 32-D descriptors; row i of `order` takes descriptor
// order[i] of the base set drawn from `seed`.
ImageFeatures Synthetic(const std::string& name, const std::vector<int>& order, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  const int n = static_cast<int>(order.size());
  cv::Mat base(n, 32, CV_32F);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 32; ++j) base.at<float>(i, j) = u(rng);
    cv::normalize(base.row(i), base.row(i));
  }
  ImageFeatures f;
  f.name = name;
  f.width = 100;
  f.height = 100;
  f.descriptors.create(n, 32, CV_32F);
  for (int i = 0; i < n; ++i) {
    base.row(order[i]).copyTo(f.descriptors.row(i));
    Keypoint k;
    k.x = 1.5f + order[i];
    k.y = 2.5f + order[i] % 7;
    k.score = 1;
    f.keypoints.push_back(k);
  }
  f.descriptor_kind = "rootsift";
  return f;
}

void WriteFeatures(const fs::path& path, const std::vector<ImageFeatures>& images) {
  FeatureWriterOptions o;
  o.output = path.string();
  auto writer = FeatureWriter::Create(o);
  for (const auto& f : images) writer->Write(f);
  writer->Commit();
}

std::vector<int> Identity(int n) {
  std::vector<int> v(n);
  std::iota(v.begin(), v.end(), 0);
  return v;
}

struct Dataset {
  H5T_class_t type_class = H5T_NO_CLASS;
  size_t type_size = 0;
  std::vector<double> values;
};

Dataset ReadDataset(const fs::path& file, const std::string& name) {
  const io::Hdf5Handle f(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  EXPECT_TRUE(f.valid()) << file;
  const io::Hdf5Handle set(H5Dopen2(f.get(), name.c_str(), H5P_DEFAULT));
  Dataset d;
  if (!set.valid()) {
    ADD_FAILURE() << "no dataset " << name << " in " << file;
    return d;
  }
  const io::Hdf5Handle type(H5Dget_type(set.get()));
  d.type_class = H5Tget_class(type.get());
  d.type_size = H5Tget_size(type.get());
  const io::Hdf5Handle space(H5Dget_space(set.get()));
  d.values.resize(H5Sget_simple_extent_npoints(space.get()));
  if (!d.values.empty()) {
    H5Dread(set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, d.values.data());
  }
  return d;
}

MatchFeaturesOptions Options(const fs::path& dir) {
  MatchFeaturesOptions o;
  o.features = (dir / "features.h5").string();
  o.output = (dir / "matches.h5").string();
  return o;
}

TEST(MatchPairKeyTest, IsHlocsNamesToPair) {
  EXPECT_EQ(MatchPairKey("a.jpg", "b.jpg"), "a.jpg/b.jpg");
  EXPECT_EQ(MatchPairKey("night/x/1.jpg", "day/2.jpg"), "night-x-1.jpg/day-2.jpg");
}

TEST(PairsFileTest, ReadsPairsSkippingCommentsAndBlankLines) {
  const fs::path path = test::ScratchDir() / "pairs.txt";
  test::WriteFile(path, "# a comment\na.jpg b.jpg\n\n  c/d.jpg\te.jpg  \r\nb.jpg a.jpg");
  const auto pairs = ReadPairsFile(path.string());
  ASSERT_EQ(pairs.size(), 3u);
  EXPECT_EQ(pairs[0].name0, "a.jpg");
  EXPECT_EQ(pairs[0].name1, "b.jpg");
  EXPECT_EQ(pairs[0].source, path.string() + ":2");
  EXPECT_EQ(pairs[1].name0, "c/d.jpg");
  EXPECT_EQ(pairs[1].name1, "e.jpg");
  EXPECT_EQ(pairs[2].source, path.string() + ":5");
}

TEST(PairsFileTest, BadLineAndMissingFileNameTheFile) {
  const fs::path dir = test::ScratchDir();
  test::WriteFile(dir / "bad.txt", "a.jpg b.jpg\na.jpg b.jpg c.jpg\n");
  try {
    ReadPairsFile((dir / "bad.txt").string());
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr((dir / "bad.txt").string() + ":2: expected two image names"));
  }
  try {
    ReadPairsFile((dir / "missing.txt").string());
    FAIL() << "no error";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr((dir / "missing.txt").string()));
  }
}

TEST(PairGenerationTest, ExhaustiveAndSequentialCounts) {
  const std::vector<std::string> names = {"e", "b", "a", "d", "c", "b"};
  const auto all = ExhaustivePairs(names);
  ASSERT_EQ(all.size(), 10u);  // 5 distinct names
  EXPECT_EQ(all.front().name0, "a");
  EXPECT_EQ(all.front().name1, "b");
  EXPECT_EQ(all.back().name0, "d");
  EXPECT_EQ(all.back().name1, "e");
  for (const auto& p : all) EXPECT_LT(p.name0, p.name1);
  const auto seq = SequentialPairs(names, 2);
  ASSERT_EQ(seq.size(), 7u);  // 2 + 2 + 2 + 1
  EXPECT_EQ(seq[0].name1, "b");
  EXPECT_EQ(seq[1].name1, "c");
  EXPECT_EQ(seq[6].name0, "d");
  EXPECT_EQ(seq[6].name1, "e");
  EXPECT_EQ(SequentialPairs(names, 100).size(), 10u);
  EXPECT_THROW(SequentialPairs(names, 0), InvalidArgument);
}

TEST(MatchFeaturesOptionsTest, CheckNamesTheBadOption) {
  MatchFeaturesOptions o;
  o.features = "f.h5";
  o.output = "m.h5";
  std::string error;
  EXPECT_TRUE(o.Check(&error)) << error;
  o.threads = 0;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_THAT(error, HasSubstr("MatchFeaturesOptions::threads = 0"));
  o.threads = 2;
  o.ransac_threshold_px = 0;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_THAT(error, HasSubstr("ransac_threshold_px"));
  o.ransac_threshold_px = 4;
  o.match.ratio = -1;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_THAT(error, HasSubstr("ratio"));
  o.match.ratio = 0.8;
  o.output = "";
  EXPECT_FALSE(o.Check(&error));
  EXPECT_THAT(error, HasSubstr("output"));
  EXPECT_THROW(MatchFeatures({}, o), InvalidArgument);
}

TEST(MatchFeaturesTest, PermutedDescriptorsGiveTheInversePermutation) {
  const fs::path dir = test::ScratchDir();
  std::vector<int> perm = Identity(200);
  std::shuffle(perm.begin(), perm.end(), std::mt19937(test::TestSeed()));
  WriteFeatures(dir / "features.h5",
                {Synthetic("a.jpg", Identity(200), 1), Synthetic("sub/b.jpg", perm, 1)});
  const MatchFeaturesOptions o = Options(dir);
  const auto s = MatchFeatures({{"a.jpg", "sub/b.jpg", ""}}, o);
  EXPECT_EQ(s.total, 1);
  EXPECT_EQ(s.written, 1);
  EXPECT_EQ(s.matches, 200);
  // Row j of b holds descriptor perm[j] of a: a's row i matches b's row j with perm[j] = i.
  const Dataset m = ReadDataset(dir / "matches.h5", "a.jpg/sub-b.jpg/matches0");
  EXPECT_EQ(m.type_class, H5T_INTEGER);
  EXPECT_EQ(m.type_size, 4u);
  ASSERT_EQ(m.values.size(), 200u);
  for (int j = 0; j < 200; ++j) EXPECT_EQ(m.values[perm[j]], j) << j;
  const Dataset sc = ReadDataset(dir / "matches.h5", "a.jpg/sub-b.jpg/matching_scores0");
  EXPECT_EQ(sc.type_class, H5T_FLOAT);
  EXPECT_EQ(sc.type_size, 4u);
  ASSERT_EQ(sc.values.size(), 200u);
  for (double v : sc.values) EXPECT_NEAR(v, 1.0, 1e-5);  // identical unit vectors
}

TEST(MatchFeaturesTest, UnrelatedDescriptorsAreMostlyRejectedByTheRatio) {
  const fs::path dir = test::ScratchDir();
  WriteFeatures(dir / "features.h5",
                {Synthetic("a", Identity(300), 1), Synthetic("b", Identity(300), 2)});
  const auto s = MatchFeatures({{"a", "b", ""}}, Options(dir));
  EXPECT_LT(s.matches, 30);  // random 32-D unit vectors: second neighbours are about as close
  const Dataset m = ReadDataset(dir / "matches.h5", "a/b/matches0");
  const auto kept =
      std::count_if(m.values.begin(), m.values.end(), [](double v) { return v >= 0; });
  EXPECT_EQ(kept, s.matches);
}

TEST(MatchFeaturesTest, RepeatsAndReversedPairsAreMatchedOnce) {
  const fs::path dir = test::ScratchDir();
  WriteFeatures(dir / "features.h5",
                {Synthetic("a", Identity(50), 1), Synthetic("b", Identity(50), 1)});
  const auto s = MatchFeatures({{"a", "b", ""}, {"b", "a", ""}, {"a", "b", ""}}, Options(dir));
  EXPECT_EQ(s.total, 1);
  EXPECT_EQ(s.duplicates, 2);
  EXPECT_EQ(s.written, 1);
}

TEST(MatchFeaturesTest, UnknownImageCollidingKeysAndMissingDescriptorsAreClearErrors) {
  const fs::path dir = test::ScratchDir();
  ImageFeatures no_desc = Synthetic("plain", Identity(10), 3);
  no_desc.descriptors = cv::Mat();
  no_desc.descriptor_kind = "";
  WriteFeatures(dir / "features.h5",
                {Synthetic("a", Identity(20), 1),
                 Synthetic("x/y", Identity(20), 1),
                 Synthetic("x-y", Identity(20), 1),
                 no_desc});
  const MatchFeaturesOptions o = Options(dir);
  EXPECT_THAT(test::ErrorOf<InvalidArgument>([&] {
                MatchFeatures({{"a", "nope", "pairs.txt:7"}}, o);
              }),
              HasSubstr("pairs.txt:7: image 'nope' is not in the features file " + o.features));
  EXPECT_THAT(test::ErrorOf<InvalidArgument>([&] {
                MatchFeatures({{"a", "x/y", ""}, {"a", "x-y", ""}}, o);
              }),
              HasSubstr("a/x-y"));
  EXPECT_THAT(test::ErrorOf<IoError>([&] {
                MatchFeatures({{"a", "plain", ""}}, o);
              }),
              HasSubstr(o.features + ": image 'plain' has no descriptors"));
  MatchFeaturesOptions same = o;
  same.output = o.features;
  EXPECT_THAT(test::ErrorOf<InvalidArgument>([&] {
                MatchFeatures({{"a", "a", ""}}, same);
              }),
              HasSubstr("the output is the features file"));
  EXPECT_FALSE(fs::exists(o.output));  // nothing was written
}

std::map<std::string, std::vector<double>> AllMatches(const fs::path& file,
                                                      const std::vector<ImagePair>& pairs) {
  std::map<std::string, std::vector<double>> out;
  for (const auto& p : pairs) {
    const std::string key = MatchPairKey(p.name0, p.name1);
    out[key] = ReadDataset(file, key + "/matches0").values;
    const auto scores = ReadDataset(file, key + "/matching_scores0").values;
    out[key].insert(out[key].end(), scores.begin(), scores.end());
  }
  return out;
}

TEST(MatchFeaturesTest, ThreadCountDoesNotChangeTheOutputAndResumeSkipsStoredPairs) {
  const fs::path dir = test::ScratchDir();
  std::vector<ImageFeatures> images;
  for (int i = 0; i < 6; ++i) {
    std::vector<int> order = Identity(120);
    std::shuffle(order.begin(), order.end(), std::mt19937(i));
    images.push_back(Synthetic("img" + std::to_string(i), order, 1 + i % 2));
  }
  WriteFeatures(dir / "features.h5", images);
  std::vector<std::string> names;
  for (const auto& f : images) names.push_back(f.name);
  const auto pairs = ExhaustivePairs(names);
  MatchFeaturesOptions o = Options(dir);
  o.verify = GeometricVerification::kHomography;
  o.threads = 1;
  o.output = (dir / "one.h5").string();
  o.checkpoint_seconds = 1e-9;  // a checkpoint after every batch but the last (8 pairs each)
  const auto first = MatchFeatures(pairs, o);
  EXPECT_EQ(first.written, 15);
  EXPECT_EQ(first.checkpoints, 1);
  o.checkpoint_seconds = 120;
  o.threads = 3;
  o.output = (dir / "three.h5").string();
  MatchFeatures(pairs, o);
  const auto one = AllMatches(dir / "one.h5", pairs);
  EXPECT_EQ(one, AllMatches(dir / "three.h5", pairs));

  // Resume: the first 4 pairs are done; the rest are added, the stored ones are kept.
  o.output = (dir / "part.h5").string();
  MatchFeatures({pairs.begin(), pairs.begin() + 4}, o);
  o.resume = true;
  const auto s = MatchFeatures(pairs, o);
  EXPECT_EQ(s.skipped, 4);
  EXPECT_EQ(s.written, 11);
  EXPECT_EQ(AllMatches(dir / "part.h5", pairs), one);
  // Other settings are refused, naming the setting.
  o.match.ratio = 0.9;
  EXPECT_THAT(test::ErrorOf<InvalidArgument>([&] { MatchFeatures(pairs, o); }), HasSubstr("ratio"));
}

}  // namespace
}  // namespace ness
