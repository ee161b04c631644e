// SPDX-License-Identifier: MIT
// A device self-check: builds every kernel program ness ships (through the program cache) and
// runs a small kernel whose result is compared with the host. `ness selfcheck` prints it.
#pragma once

#include <string>
#include <vector>

#include "ness/device.hpp"

namespace ness {

struct SelfCheckReport {
  DeviceInfo device;
  std::vector<std::string> programs;  // every kernels/*.cl built
  int compiled = 0;                   // built from source in this call
  int disk_hits = 0;                  // loaded from the on-disk program cache
  std::string cache_dir;              // "" when the disk cache is off
  double build_seconds = 0;           // wall time to get every program
  double max_abs_error = 0;           // of the self-check kernel vs the host
  bool passed = false;

  std::string Summary() const;
};

// Throws DeviceError / BuildError / InvalidArgument on failure to open or build.
SelfCheckReport RunSelfCheck(const DeviceOptions& options);

}  // namespace ness
