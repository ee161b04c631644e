// SPDX-License-Identifier: MIT
// Pair lists for ness::MatchFeatures (ness/match_features.hpp): hloc's pair key, the pairs text
// file, and the exhaustive and sequential pair generators.
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "ness/error.hpp"
#include "ness/match_features.hpp"

namespace ness {

namespace {

std::vector<std::string> SortedUnique(std::vector<std::string> names) {
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  return names;
}

}  // namespace

std::string MatchPairKey(const std::string& name0, const std::string& name1) {
  std::string a = name0, b = name1;
  std::replace(a.begin(), a.end(), '/', '-');
  std::replace(b.begin(), b.end(), '/', '-');
  return a + "/" + b;
}

std::vector<ImagePair> ReadPairsFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot read the pairs file: " + std::strerror(errno));
  std::vector<ImagePair> pairs;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream fields(line);
    std::vector<std::string> names;
    for (std::string f; fields >> f;) names.push_back(f);
    if (names.empty() || names[0][0] == '#') continue;
    const std::string where = path + ":" + std::to_string(number);
    if (names.size() != 2) {
      throw IoError(where + ": expected two image names separated by white space, found " +
                    std::to_string(names.size()) + " field(s)");
    }
    pairs.push_back({names[0], names[1], where});
  }
  if (in.bad()) throw IoError(path + ": cannot read the pairs file");
  return pairs;
}

std::vector<ImagePair> ExhaustivePairs(std::vector<std::string> names) {
  names = SortedUnique(std::move(names));
  std::vector<ImagePair> pairs;
  for (size_t i = 0; i < names.size(); ++i) {
    for (size_t j = i + 1; j < names.size(); ++j) pairs.push_back({names[i], names[j], ""});
  }
  return pairs;
}

std::vector<ImagePair> SequentialPairs(std::vector<std::string> names, int window) {
  if (window < 1) {
    throw InvalidArgument("SequentialPairs: window = " + std::to_string(window) + " must be >= 1");
  }
  names = SortedUnique(std::move(names));
  std::vector<ImagePair> pairs;
  for (size_t i = 0; i < names.size(); ++i) {
    for (size_t j = i + 1; j < names.size() && j <= i + static_cast<size_t>(window); ++j) {
      pairs.push_back({names[i], names[j], ""});
    }
  }
  return pairs;
}

}  // namespace ness
