// SPDX-License-Identifier: MIT
// `ness merge`: joins the HDF5 outputs of `ness extract --shard K/N` runs (or other outputs of
// the same settings) into one file (ness/feature_merge.hpp, docs/extraction.md).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "ness/error.hpp"
#include "ness/feature_merge.hpp"

#include "cli/commands.hpp"
#include "cli/progress.hpp"

namespace ness::cli {

namespace {

void RunMerge(const FeatureMergeOptions& options, bool quiet) {
  const FeatureMergeSummary s = MergeFeatureFiles(options, StderrProgress(quiet, "ness merge: "));
  if (!s.missing_shards.empty()) {
    std::string missing;
    for (const int k : s.missing_shards) {
      missing += (missing.empty() ? "" : ", ") + std::to_string(k);
    }
    std::fprintf(stderr,
                 "ness merge: warning: %zu of the %d shards missing (--allow-missing): K = %s\n",
                 s.missing_shards.size(),
                 s.shard_count,
                 missing.c_str());
  }
  std::printf(
      "merged %lld images from %d file(s)%s; output: %s\n",
      s.images,
      s.inputs,
      s.shard_count > 0 ? (" (shards of " + std::to_string(s.shard_count) + ")").c_str() : "",
      options.output.c_str());
}

}  // namespace

void RegisterMergeCommand(CLI::App& app) {
  auto options = std::make_shared<FeatureMergeOptions>();
  auto quiet = std::make_shared<bool>(false);
  CLI::App* c = app.add_subcommand(
      "merge",
      "Join HDF5 feature files of `ness extract --shard K/N` (same settings, disjoint images) "
      "into one file");
  c->add_option("--output,-o", options->output, "the merged HDF5 file (none of the inputs)")
      ->required();
  c->add_flag("--allow-missing",
              options->allow_missing_shards,
              "merge although some shards K of N are not given (a warning lists them)");
  c->add_flag("--quiet", *quiet, "no line per input on stderr");
  c->add_option("inputs", options->inputs, "the HDF5 shard files (features.K-of-N.h5 ...)")
      ->required();
  c->callback([options, quiet] { RunMerge(*options, *quiet); });
}

}  // namespace ness::cli
