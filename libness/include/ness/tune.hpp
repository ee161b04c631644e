// SPDX-License-Identifier: MIT
// `ness tune`: searches the conv kernels' tile sizes for one device and kernel profile and
// stores the winners next to the OpenCL program cache ("<cache dir>/nn_tiles.json", keyed by
// device name and driver version), where the U-Net engine picks them up.
#pragma once

#include <string>
#include <vector>

#include "ness/device.hpp"
#include "ness/progress.hpp"

namespace ness {

struct TuneOptions {
  DeviceOptions device;
  std::string profile;  // "cpu" / "gpu"; empty: as the engine would choose for the device
  int width = 320;      // size of the full-resolution layer timed (pixels)
  int height = 240;
  int repeats = 3;        // best of this many timed runs per candidate
  bool save = true;       // write the winners into the tuned-tiles file
  std::string cache_dir;  // empty: the program cache's directory ($NESS_CL_CACHE_DIR, XDG)

  bool Check(std::string* error) const;
};

struct TuneReport {
  DeviceInfo device;
  std::string profile;    // "cpu" / "gpu"
  double default_ms = 0;  // profile defaults: fwd + bwd-data + bwd-weights, both layers
  double best_ms = 0;     // the winners, same work
  int candidates = 0;
  int rejected = 0;
  std::vector<std::string> winners;  // "name=value" of every tile size the search varies
  std::vector<std::string> log;      // one line per candidate
  std::string saved_path;            // "" when not saved

  std::string Summary() const;
};

// Throws InvalidArgument (bad options; saving with the disk cache off), DeviceError,
// BuildError, IoError (the file cannot be written).
TuneReport RunTune(const TuneOptions& options, const ProgressCallback& progress = {});

}  // namespace ness
