// SPDX-License-Identifier: MIT
// RunTune: the conv tile search of host/launch/nn/nn_tuning.hpp behind the public API.
#include "ness/tune.hpp"

#include <sstream>

#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "host/launch/nn/nn_tuning.hpp"
#include "host/program_cache.hpp"
#include "host/runtime.hpp"

namespace ness {

bool TuneOptions::Check(std::string* error) const {
  if (!device.Check(error)) return false;
  host::nn::NnProfile p;
  if (!profile.empty() && !host::nn::ParseNnProfile(profile, &p)) {
    if (error) *error = "--profile must be 'cpu' or 'gpu', not '" + profile + "'";
    return false;
  }
  host::nn::TuneSearchOptions search;
  search.width = width;
  search.height = height;
  search.repeats = repeats;
  return search.Check(error);
}

std::string TuneReport::Summary() const {
  std::ostringstream s;
  s << "device: " << Describe(device) << "\nprofile: " << profile << "\ncandidates: " << candidates
    << " (" << rejected << " rejected)\ndefaults: " << default_ms << " ms\nbest: " << best_ms
    << " ms (" << (best_ms > 0 ? default_ms / best_ms : 0) << "x)\ntiles:";
  for (const auto& w : winners) s << " " << w;
  s << "\n";
  if (!saved_path.empty()) s << "saved: " << saved_path << "\n";
  return s.str();
}

TuneReport RunTune(const TuneOptions& options, const ProgressCallback& progress) {
  util::ThrowIfInvalid(options);
  const std::string cache_dir =
      options.cache_dir.empty() ? host::ProgramCache::DefaultDiskDir() : options.cache_dir;
  if (options.save && cache_dir.empty()) {
    throw InvalidArgument(
        "the program cache is off (NESS_CL_CACHE_DIR=off): nowhere to store tuned tiles; "
        "set a cache directory or do not save");
  }
  auto rt = host::Runtime::Create(options.device, cache_dir);
  host::nn::TuneSearchOptions search;
  // The profile the engine would pick, ignoring earlier tuned tiles.
  search.profile = host::nn::NnProfileForDevice(rt->info(), options.profile);
  search.isa = host::nn::NnIsaForDevice(rt->info());
  search.width = options.width;
  search.height = options.height;
  search.repeats = options.repeats;
  const auto result = host::nn::TuneConvTiles(*rt, search, progress);
  TuneReport report;
  report.device = rt->info();
  report.profile = host::nn::NnProfileName(search.profile);
  report.default_ms = result.default_ms;
  report.best_ms = result.best_ms;
  report.candidates = result.candidates;
  report.rejected = result.rejected;
  report.log = result.log;
  report.winners = host::nn::SearchedTileValues(result.best);
  if (options.save) {
    report.saved_path = host::nn::TunedTilesPath(cache_dir);
    host::nn::StoreTunedTiles(report.saved_path, rt->info(), result.best);
  }
  return report;
}

}  // namespace ness
