// SPDX-License-Identifier: MIT
// The training data lists: train and validation photos are disjoint from each other and from
// the benchmark photos (by file name and by scene, i.e. the name without trailing digits and a
// stereo/sequence suffix), and every line is a relative path to an image file.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "ness/image_input.hpp"

#include "libness/src/training/image_list.hpp"
#include "tests/test_util.hpp"

namespace ness::training {
namespace {

std::vector<std::string> Entries(const std::string& rel, int column = 0) {
  std::ifstream in(test::SourceDir() + "/" + rel);
  EXPECT_TRUE(in.good()) << rel;
  std::vector<std::string> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::string first = line.substr(0, line.find(' '));
    std::string second = line.find(' ') == std::string::npos ? "" : line.substr(line.find(' ') + 1);
    out.push_back(column == 0 ? first : second);
  }
  return out;
}

std::string Scene(const std::string& path) {
  std::string name = path.substr(path.find_last_of('/') + 1);
  name = name.substr(0, name.find('.'));
  while (!name.empty() && std::isdigit(static_cast<unsigned char>(name.back()))) name.pop_back();
  for (const char* suffix : {"_left", "_right", "L", "R", "A", "B"}) {
    const std::string s = suffix;
    if (name.size() > s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0) {
      name.resize(name.size() - s.size());
      break;
    }
  }
  return name;
}

TEST(DataLists, TrainValAndBenchmarkAreDisjoint) {
  const auto train = Entries("data_lists/training/train.txt");
  const auto val = Entries("data_lists/training/val.txt");
  const auto bench = Entries("data_lists/photos/benchmark_photos.txt");
  ASSERT_GE(train.size(), 20u);
  ASSERT_GE(val.size(), 4u);
  std::set<std::string> train_scenes;
  for (const auto& p : train) {
    EXPECT_NE(p[0], '/') << p << " must be relative to the extraction root";
    EXPECT_TRUE(HasImageExtension(p)) << p;
    train_scenes.insert(Scene(p));
  }
  std::set<std::string> val_scenes;
  for (const auto& p : val) {
    EXPECT_EQ(train_scenes.count(Scene(p)), 0u) << p << " is also a training scene";
    val_scenes.insert(Scene(p));
  }
  for (const auto& p : bench) {
    EXPECT_EQ(train_scenes.count(Scene(p)), 0u) << p << " is a training scene";
    EXPECT_EQ(val_scenes.count(Scene(p)), 0u) << p << " is a validation scene";
  }
  EXPECT_EQ(train_scenes.count("building"), 0u) << "the demo image must stay held out";
}

}  // namespace
}  // namespace ness::training
