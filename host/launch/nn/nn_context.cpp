// SPDX-License-Identifier: MIT
// NnContext: kernel cache, launch and timing for the U-Net launchers; per-device tile profiles.
#include "host/launch/nn/nn_context.hpp"

#include "ness/error.hpp"

namespace ness::host::nn {

NnTiles NnTiles::ForDevice(const Runtime& rt) {
  (void)rt;  // One (CPU) profile so far; GPUs get the same register-tiled kernels.
  return NnTiles{};
}

bool NnTiles::Check(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = "Invalid NnTiles: " + what;
    return false;
  };
  if (conv_owb < 1 || conv_owb > 16) return fail("conv_owb must be in [1, 16]");
  if (bwdw_icb != 1 && bwdw_icb != 2 && bwdw_icb != 4) return fail("bwdw_icb must be 1, 2 or 4");
  if (bwdw_min_items < 1) return fail("bwdw_min_items must be >= 1");
  if (bwdw_chunk_bytes < 0) return fail("bwdw_chunk_bytes must be >= 0");
  if (bwdw_max_partials < 1) return fail("bwdw_max_partials must be >= 1");
  if (convt_owb < 1 || convt_owb > 8) return fail("convt_owb must be in [1, 8]");
  if (convt_bwd_owb < 1 || convt_bwd_owb > 16) return fail("convt_bwd_owb must be in [1, 16]");
  return true;
}

void NnContext::set_tiles(const NnTiles& tiles) {
  std::string error;
  if (!tiles.Check(&error)) throw InvalidArgument(error);
  tiles_ = tiles;
}

cl::Kernel& NnContext::Kernel(const std::string& file,
                              const std::string& name,
                              Real real,
                              const std::string& options) {
  auto key = std::make_tuple(file, name, static_cast<int>(real), options);
  auto it = kernels_.find(key);
  if (it != kernels_.end()) return it->second;
  std::string all = std::string("-DREAL=") + RealName(real);
  if (real == Real::kDouble) all += " -DREAL_IS_DOUBLE=1";
  if (!options.empty()) all += " " + options;
  cl::Kernel kernel = rt_.GetKernel("nn/" + file, name, all);
  return kernels_.emplace(key, kernel).first->second;
}

void NnContext::Run(cl::Kernel& kernel, const cl::NDRange& global) {
  Launch(rt_.queue(), kernel, global, cl::NullRange, timer_);
}

}  // namespace ness::host::nn
