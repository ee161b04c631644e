// SPDX-License-Identifier: MIT
// `ness match`: matches the features of an hloc-layout HDF5 file (`ness extract`) for a pairs
// file, all pairs or sequential pairs, and writes hloc's matches layout; or those of a COLMAP
// database (`ness extract --format colmap-db`) into its matches tables (docs/matching.md).
// Resumable; Ctrl-C stops after the current batch of pairs and commits what is done.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "ness/error.hpp"
#include "ness/match_features.hpp"

#include "base/util/check_options.hpp"
#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "cli/stop_signals.hpp"

namespace ness::cli {

namespace {

struct MatchArgs {
  std::string features;
  std::string database;
  std::string pairs;
  bool exhaustive = false;
  int sequential = 0;
  std::string output;
  std::string ratio = "0.8";
  bool mutual = true;
  std::string verify = "none";
  double ransac_threshold = MatchFeaturesOptions{}.ransac_threshold_px;
  int threads = 2;
  bool resume = false;
  double checkpoint_seconds = MatchFeaturesOptions{}.checkpoint_seconds;
  std::string progress = "auto";
};

// --ratio: "none" or a number > 0.
void ParseRatio(const std::string& text, MatchOptions* match) {
  if (text == "none") {
    match->use_ratio = false;
    return;
  }
  char* end = nullptr;
  const double r = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !(r > 0) || r > 1e9) {
    throw InvalidArgument("--ratio = '" + text + "' must be a number > 0 or 'none'");
  }
  match->ratio = r;
}

std::vector<ImagePair> PairsOf(const MatchArgs& args) {
  const int sources =
      (args.pairs.empty() ? 0 : 1) + (args.exhaustive ? 1 : 0) + (args.sequential != 0 ? 1 : 0);
  if (sources != 1) {
    throw InvalidArgument("give exactly one of --pairs FILE, --exhaustive, --sequential N");
  }
  if (!args.pairs.empty()) return ReadPairsFile(args.pairs);
  const std::vector<std::string> names =
      args.database.empty() ? ListFeatureImages(args.features) : ListDatabaseImages(args.database);
  if (args.exhaustive) return ExhaustivePairs(names);
  RequireRange("--sequential", args.sequential, 1, 1e9);
  return SequentialPairs(names, args.sequential);
}

void RunMatch(const MatchArgs& args) {
  if (args.database.empty() && (args.features.empty() || args.output.empty())) {
    throw InvalidArgument("give --features FILE and --output FILE, or --database FILE");
  }
  if (!args.database.empty() && (!args.features.empty() || !args.output.empty())) {
    throw InvalidArgument(
        "--database is both the features and the output: give no --features / --output");
  }
  MatchFeaturesOptions options;
  options.features = args.features;
  options.output = args.output;
  options.database = args.database;
  ParseRatio(args.ratio, &options.match);
  options.match.mutual = args.mutual;
  options.verify = ParseGeometricVerification(args.verify);
  RequireRange("--ransac-threshold", args.ransac_threshold, 1e-6, 1e6);
  options.ransac_threshold_px = args.ransac_threshold;
  RequireRange("--threads", args.threads, 1, 256);
  options.threads = args.threads;
  options.resume = args.resume;
  RequireRange("--checkpoint-seconds", args.checkpoint_seconds, 0, 1e9);
  options.checkpoint_seconds = args.checkpoint_seconds;
  util::ThrowIfInvalid(options);
  const ProgressReporter::Mode mode = ProgressReporter::ParseMode(args.progress);
  const std::vector<ImagePair> pairs = PairsOf(args);

  std::unique_ptr<ProgressReporter> progress;
  MatchFeaturesCallbacks callbacks;
  callbacks.progress = [&](const MatchFeaturesProgress& p) {
    if (!progress) {
      progress = std::make_unique<ProgressReporter>(mode, p.total, 5.0, "pairs", "ness match");
    }
    progress->Update(p.done, 0, p.seconds);
  };
  MatchFeaturesSummary s;
  {
    const StopSignals stop;
    callbacks.cancel = stop.cancel();
    s = MatchFeatures(pairs, options, callbacks);
  }
  if (progress) progress->Finish(s.written + s.skipped, 0, s.seconds);
  for (const auto& stale : s.stale_files_removed) {
    std::fprintf(stderr, "ness match: removed %s (left by a run that ended)\n", stale.c_str());
  }
  std::printf(
      "matched %d of %d pairs (%lld matches, %.1f per pair), %d skipped (already in the "
      "output), %d repeated pair(s) dropped, in %.2f s; output: %s\n",
      s.written,
      s.total,
      s.matches,
      s.written ? static_cast<double>(s.matches) / s.written : 0.0,
      s.skipped,
      s.duplicates,
      s.seconds,
      options.database.empty() ? options.output.c_str() : options.database.c_str());
  std::fflush(stdout);
  if (s.cancelled) {
    StopSignals::ThrowInterrupted(s.total - s.written - s.skipped, "pairs");
  }
}

}  // namespace

void RegisterMatchCommand(CLI::App& app) {
  auto args = std::make_shared<MatchArgs>();
  CLI::App* c = app.add_subcommand(
      "match",
      "Match the descriptors of an hloc HDF5 features file (ness extract) for image pairs and "
      "write hloc's matches layout, or those of a COLMAP database into it");
  c->add_option("--features", args->features, "the features file (ness extract --format hdf5)");
  c->add_option("--database",
                args->database,
                "instead of --features / --output: a COLMAP database (ness extract --format "
                "colmap-db), read and written (matches, two_view_geometries with --verify)");
  c->add_option("--pairs",
                args->pairs,
                "pairs file: one 'name0 name1' per line (hloc's format; '#' comments)");
  c->add_flag("--exhaustive", args->exhaustive, "every pair of the features file's images");
  c->add_option(
      "--sequential", args->sequential, "each image with the next N in sorted name order, N >= 1");
  c->add_option("--output,-o", args->output, "the matches file to write (HDF5)");
  c->add_option(
       "--ratio", args->ratio, "two-sided Lowe ratio R > 0, or none (docs/evaluation.md section 2)")
      ->capture_default_str();
  c->add_flag("--mutual,!--no-mutual", args->mutual, "mutual nearest neighbours (default on)");
  c->add_option("--verify", args->verify, "none|fundamental|homography: keep the USAC inliers")
      ->capture_default_str();
  c->add_option(
       "--ransac-threshold", args->ransac_threshold, "inlier threshold of --verify in pixels, > 0")
      ->capture_default_str();
  c->add_option("--threads", args->threads, "pairs matched at once, in [1, 256]")
      ->capture_default_str();
  c->add_flag("--resume", args->resume, "skip pairs already in the output");
  c->add_option("--checkpoint-seconds",
                args->checkpoint_seconds,
                "copy the output into place every T seconds, so that a hard stop keeps the "
                "pairs done (0: off)")
      ->capture_default_str();
  c->add_option("--progress", args->progress, "auto|bar|lines|none (auto: bar on a terminal)")
      ->capture_default_str();
  c->callback([args] { RunMatch(*args); });
}

}  // namespace ness::cli
