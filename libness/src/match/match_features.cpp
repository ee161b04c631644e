// SPDX-License-Identifier: MIT
// ness::MatchFeatures (ness/match_features.hpp): the pairs are checked against the features
// (an HDF5 file or a COLMAP database: io::FeatureSource), then matched in batches: the calling
// thread reads the batch's images (libhdf5 and the database connection are not shared), worker
// threads match its pairs, and the calling thread writes the results in pair order (a
// MatchSink), so the output does not depend on the thread count.
#include "ness/match_features.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <system_error>
#include <utility>

#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "base/util/enum_names.hpp"
#include "base/util/parallel_for.hpp"
#include "libness/src/io/hdf5_feature_reader.hpp"
#include "libness/src/io/hdf5_matches_writer.hpp"
#include "libness/src/match/colmap_db_matches.hpp"
#include "libness/src/match/match_sink.hpp"
#include "libness/src/match/pair_matching.hpp"

namespace ness {

namespace {

constexpr util::EnumName<GeometricVerification> kVerificationNames[] = {
    {GeometricVerification::kNone, "none"},
    {GeometricVerification::kFundamental, "fundamental"},
    {GeometricVerification::kHomography, "homography"},
};

constexpr int kMaxThreads = 256;

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The shortest decimal that reads back as `v`.
std::string Decimal(double v) {
  char buf[40];
  for (int digits = 6; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

// The settings recorded in the output and compared by resume.
io::Settings SettingsOf(const MatchFeaturesOptions& o) {
  io::Settings s = {{"matcher", "nearest neighbour, L2"},
                    {"ratio", o.match.use_ratio ? Decimal(o.match.ratio) : "none"},
                    {"mutual", o.match.mutual ? "on" : "off"},
                    {"verify", ToString(o.verify)}};
  if (o.verify != GeometricVerification::kNone) {
    s["ransac_threshold_px"] = Decimal(o.ransac_threshold_px);
    s["ransac_confidence"] = Decimal(o.ransac_confidence);
    s["ransac_max_iterations"] = std::to_string(o.ransac_max_iterations);
  }
  return s;
}

std::string Where(const ImagePair& p) { return p.source.empty() ? "pair" : p.source; }

// The distinct pairs of `pairs` (a repeat or a reversed repeat dropped, *duplicates counted),
// each naming images of `reader`. Throws InvalidArgument for an unknown image or two pairs
// with one key (MatchPairKey: hloc's file names pairs so; a database by ids, where
// `hloc_keys` is false).
std::vector<ImagePair> DistinctPairs(const std::vector<ImagePair>& pairs,
                                     const io::FeatureSource& reader,
                                     bool hloc_keys,
                                     int* duplicates) {
  auto key_of = [&](const std::string& a, const std::string& b) {
    return hloc_keys ? MatchPairKey(a, b) : a + '\n' + b;
  };
  std::map<std::string, const ImagePair*> by_key;
  std::vector<ImagePair> out;
  for (const ImagePair& p : pairs) {
    for (const std::string* name : {&p.name0, &p.name1}) {
      if (!reader.images().count(*name)) {
        throw InvalidArgument(Where(p) + ": image '" + *name + "' is not in the features " +
                              (hloc_keys ? "file " : "of the database ") + reader.path());
      }
    }
    const std::string key = key_of(p.name0, p.name1);
    const std::string reverse = key_of(p.name1, p.name0);
    const ImagePair* seen = nullptr;
    if (auto it = by_key.find(key); it != by_key.end()) seen = it->second;
    if (auto it = by_key.find(reverse); !seen && it != by_key.end()) seen = it->second;
    if (seen) {
      const bool same = (seen->name0 == p.name0 && seen->name1 == p.name1) ||
                        (seen->name0 == p.name1 && seen->name1 == p.name0);
      if (!same) {
        throw InvalidArgument(Where(p) + ": the pair ('" + p.name0 + "', '" + p.name1 +
                              "') has the same matches group as (" + "'" + seen->name0 + "', '" +
                              seen->name1 + "') of " + Where(*seen) + ": '" + key +
                              "' ('/' in names becomes '-')");
      }
      ++*duplicates;
      continue;
    }
    by_key[key] = &p;
    out.push_back(p);
  }
  return out;
}

// Every image of `pairs` has descriptors, of one length within each pair.
void CheckDescriptors(const std::vector<ImagePair>& pairs, const io::FeatureSource& reader) {
  std::map<std::string, long long> dims;
  auto dim_of = [&](const std::string& name) {
    auto it = dims.find(name);
    if (it != dims.end()) return it->second;
    long long n = 0, d = 0;
    reader.DescriptorShape(name, &n, &d);
    dims[name] = d;
    return d;
  };
  for (const ImagePair& p : pairs) {
    const long long d0 = dim_of(p.name0), d1 = dim_of(p.name1);
    if (d0 != d1) {
      throw IoError(reader.path() + ": images '" + p.name0 + "' and '" + p.name1 + "' (" +
                    Where(p) + ") have descriptors of different lengths (" + std::to_string(d0) +
                    " and " + std::to_string(d1) + ")");
    }
  }
}

// hloc's matches file as a MatchSink.
class Hdf5Sink : public match_internal::MatchSink {
 public:
  Hdf5Sink(const std::string& output, bool resume, const io::Settings& settings)
      : writer_(output, resume, settings) {}
  bool Contains(const ImagePair& p) const override {
    return writer_.Contains(MatchPairKey(p.name0, p.name1)) ||
           writer_.Contains(MatchPairKey(p.name1, p.name0));
  }
  void Write(const ImagePair& p, const match_internal::PairResult& r) override {
    writer_.Write(MatchPairKey(p.name0, p.name1), r.matches0, r.scores0);
  }
  void Checkpoint() override { writer_.Checkpoint(); }
  void Commit() override { writer_.Commit(); }
  std::vector<std::string> stale_files_removed() const override {
    return writer_.stale_files_removed();
  }

 private:
  io::Hdf5MatchesWriter writer_;
};

void CheckNotFeatures(const MatchFeaturesOptions& options) {
  std::error_code ec;
  if (std::filesystem::equivalent(options.features, options.output, ec) && !ec) {
    throw InvalidArgument(options.output + ": the output is the features file " + options.features +
                          "; choose another --output");
  }
}

}  // namespace

std::string ToString(GeometricVerification verification) {
  return util::NameOf(kVerificationNames, verification, "?");
}

GeometricVerification ParseGeometricVerification(const std::string& name) {
  if (const auto v = util::ValueNamed(kVerificationNames, name)) return *v;
  throw InvalidArgument("unknown geometric verification '" + name +
                        "' (valid: " + util::NameList(kVerificationNames) + ")");
}

bool MatchFeaturesOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& what, const std::string& value, const std::string& rule) {
    if (error) {
      *error = "Invalid MatchFeaturesOptions::" + what + " = " + value +
               ". Violated constraint: " + rule;
    }
    return false;
  };
  if (!database.empty()) {
    if (!features.empty()) return fail("features", "'" + features + "'", "empty with a database");
    if (!output.empty()) return fail("output", "'" + output + "'", "empty with a database");
  } else {
    if (features.empty()) return fail("features", "''", "non-empty (or a database)");
    if (output.empty()) return fail("output", "''", "non-empty (or a database)");
  }
  std::string match_error;
  if (!match.Check(&match_error)) {
    if (error) *error = "Invalid MatchFeaturesOptions::match: " + match_error;
    return false;
  }
  if (!(ransac_threshold_px > 0) || !std::isfinite(ransac_threshold_px)) {
    return fail("ransac_threshold_px", Decimal(ransac_threshold_px), "> 0 and finite");
  }
  if (!(ransac_confidence > 0 && ransac_confidence < 1)) {
    return fail("ransac_confidence", Decimal(ransac_confidence), "in (0, 1)");
  }
  if (ransac_max_iterations < 1) {
    return fail("ransac_max_iterations", std::to_string(ransac_max_iterations), ">= 1");
  }
  if (threads < 1 || threads > kMaxThreads) {
    return fail("threads", std::to_string(threads), "threads in [1, 256]");
  }
  if (!(checkpoint_seconds >= 0)) {
    return fail("checkpoint_seconds", Decimal(checkpoint_seconds), ">= 0");
  }
  return true;
}

std::vector<std::string> ListFeatureImages(const std::string& features) {
  const io::Hdf5FeatureReader reader(features);
  return {reader.images().begin(), reader.images().end()};
}

std::vector<std::string> ListDatabaseImages(const std::string& database) {
  return match_internal::ListColmapDbImages(database);
}

namespace {

// The pairs of `distinct` that `sink` lacks, matched from `reader` and written to `sink`.
void MatchPairs(const std::vector<ImagePair>& distinct,
                const MatchFeaturesOptions& options,
                const MatchFeaturesCallbacks& callbacks,
                const io::FeatureSource& reader,
                match_internal::MatchSink& writer,
                Clock::time_point start,
                MatchFeaturesSummary* summary_out) {
  MatchFeaturesSummary& summary = *summary_out;
  summary.total = static_cast<int>(distinct.size());
  summary.stale_files_removed = writer.stale_files_removed();
  std::vector<ImagePair> todo;
  for (const ImagePair& p : distinct) {
    if (writer.Contains(p)) {
      ++summary.skipped;
    } else {
      todo.push_back(p);
    }
  }
  CheckDescriptors(todo, reader);

  auto report = [&] {
    if (callbacks.progress) {
      callbacks.progress({summary.written + summary.skipped, summary.total, SecondsSince(start)});
    }
  };
  report();
  const size_t batch = static_cast<size_t>(8 * options.threads);
  std::map<std::string, io::StoredFeatures> cache;  // the images of the current batch
  auto last_checkpoint = Clock::now();
  double checkpoint_cost = 0;
  for (size_t begin = 0; begin < todo.size(); begin += batch) {
    if (callbacks.cancel && callbacks.cancel->load()) {
      summary.cancelled = true;
      break;
    }
    const size_t end = std::min(todo.size(), begin + batch);
    std::set<std::string> needed;
    for (size_t i = begin; i < end; ++i) {
      needed.insert(todo[i].name0);
      needed.insert(todo[i].name1);
    }
    for (auto it = cache.begin(); it != cache.end();) {
      it = needed.count(it->first) ? std::next(it) : cache.erase(it);
    }
    for (const auto& name : needed) {
      if (!cache.count(name)) cache.emplace(name, reader.Read(name));
    }
    std::vector<match_internal::PairResult> results(end - begin);
    util::ParallelFor(results.size(), options.threads, [&](size_t k) {
      const ImagePair& p = todo[begin + k];
      results[k] = match_internal::MatchPair(cache.at(p.name0), cache.at(p.name1), options);
    });
    for (size_t k = 0; k < results.size(); ++k) {
      const ImagePair& p = todo[begin + k];
      writer.Write(p, results[k]);
      summary.matches += results[k].num_matches;
      ++summary.written;
    }
    report();
    const double since = SecondsSince(last_checkpoint);
    if (options.checkpoint_seconds > 0 && end < todo.size() &&
        since >= std::max(options.checkpoint_seconds, 20 * checkpoint_cost)) {
      const auto t = Clock::now();
      writer.Checkpoint();
      checkpoint_cost = SecondsSince(t);
      last_checkpoint = Clock::now();
      ++summary.checkpoints;
    }
  }
  writer.Commit();
}

}  // namespace

MatchFeaturesSummary MatchFeatures(const std::vector<ImagePair>& pairs,
                                   const MatchFeaturesOptions& options,
                                   const MatchFeaturesCallbacks& callbacks) {
  util::ThrowIfInvalid(options);
  const auto start = Clock::now();
  MatchFeaturesSummary summary;
  if (!options.database.empty()) {
    match_internal::ColmapDbMatches db(options, SettingsOf(options));
    const std::vector<ImagePair> distinct = DistinctPairs(pairs, db, false, &summary.duplicates);
    MatchPairs(distinct, options, callbacks, db, db, start, &summary);
  } else {
    CheckNotFeatures(options);
    const io::Hdf5FeatureReader reader(options.features);
    const std::vector<ImagePair> distinct = DistinctPairs(pairs, reader, true, &summary.duplicates);
    Hdf5Sink writer(options.output, options.resume, SettingsOf(options));
    MatchPairs(distinct, options, callbacks, reader, writer, start, &summary);
  }
  summary.seconds = SecondsSince(start);
  return summary;
}

}  // namespace ness
