// SPDX-License-Identifier: MIT
// Tuned tile sizes of the conv kernels per device (`ness tune`, docs/engine.md section 6): a search
// over a small grid of NnTiles for one profile, timed on representative U-Net layers, and the JSON
// store next to the program cache that NnTiles::ForDevice reads.
//
// File <cache dir>/nn_tiles.json (written to a temporary file, then renamed):
//   {"format": "ness-nn-tiles-v1",
//    "devices": {"<device name> | <driver version>": {"profile": "cpu", "conv_owb": 16, ...}}}
// Unknown or missing fields keep the profile's defaults; an unreadable file or an invalid entry
// is ignored (one line on stderr), never fatal.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "host/launch/nn/nn_context.hpp"

namespace ness::host::nn {

// "<cache_dir>/nn_tiles.json"; "" when cache_dir is "" (disk cache off: nothing is read).
std::string TunedTilesPath(const std::string& cache_dir);
// The key of a device in the file: "<name> | <driver version>".
std::string TunedTilesKey(const DeviceInfo& device);

// The stored tiles of `device` into *tiles. False (tiles untouched) when the file or the entry
// is missing, unreadable or invalid.
bool LoadTunedTiles(const std::string& path, const DeviceInfo& device, NnTiles* tiles);
// Adds or replaces the entry of `device`, keeping the others; `source` ("ness tune" or "auto")
// is stored with it. Throws IoError naming the path.
void StoreTunedTiles(const std::string& path,
                     const DeviceInfo& device,
                     const NnTiles& tiles,
                     const std::string& source = "ness tune");

// "name=value" of every tile size the search varies for tiles.profile, fwd/bwd-data stage
// first (what `ness tune` reports as the winners).
std::vector<std::string> SearchedTileValues(const NnTiles& tiles);

struct TuneSearchOptions {
  NnProfile profile = NnProfile::kCpu;
  NnIsa isa = NnIsa::kAvx512;  // the CPU class whose defaults start the search
  int width = 320;  // full-resolution layer size; the second layer runs at width/4 x height/4
  int height = 240;
  int repeats = 3;  // best of this many timed runs per candidate
  // Keep only candidates whose outputs equal the defaults' bit for bit (tiles that change only
  // the work split, not the arithmetic), so that the winners never change a result.
  bool bit_exact = false;
  // Only the fwd/bwd-data stage (the tiles inference uses); the bwd-weights tiles stay the
  // defaults. Those tiles decide how many outputs a work-item computes, never the order of a
  // sum, so a bit-exact winner is bit-exact on every layer shape.
  bool conv_stage_only = false;
  // Seconds after which no further candidate is built and checked (the ones already built are
  // still timed); 0: no limit. Building dominates on a fresh program cache.
  double budget_seconds = 0;
  bool Check(std::string* error) const;
};

struct TuneSearchResult {
  NnTiles best;
  double default_ms = 0;  // the profile defaults: fwd + bwd-data + bwd-weights, all layers
  double best_ms = 0;
  int candidates = 0;  // timed configurations
  int rejected = 0;    // configurations that failed to run or disagreed with the defaults
  std::vector<std::string> log;
};

// Times the candidates of options.profile (coordinate search: the fwd/bwd-data tiles first,
// then the bwd-weights tiles; within a stage all candidates are timed round-robin, `repeats`
// rounds, best round kept, so that machine load hits them alike) and returns the fastest.
// Every candidate's outputs must agree with those of the defaults (relative to the largest
// value, 1e-4), or it is rejected. `progress` (may be empty) gets one line per candidate.
TuneSearchResult TuneConvTiles(Runtime& rt,
                               const TuneSearchOptions& options,
                               const std::function<void(const std::string&)>& progress = {});

// The automatic first-use tune of NnTiles::ForDevice: once per process and device (guarded by a
// mutex; the file is read again under it), a bit-exact search of the fwd/bwd-data stage from
// `defaults` over the U-Net's layer shapes, bounded by a few seconds, whose winners are stored in
// `path` with "source": "auto" (a later `ness tune` replaces them). One notice goes to Warn when it
// starts. Any failure is a Warn and returns `defaults`; never throws.
NnTiles AutoTuneTiles(Runtime& rt, const NnTiles& defaults, const std::string& path);

}  // namespace ness::host::nn
