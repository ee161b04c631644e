// SPDX-License-Identifier: MIT
// NnContext: kernel cache, launch and timing for the U-Net launchers; per-device tile profiles.
#include "host/launch/nn/nn_context.hpp"

#include <cctype>
#include <cstdlib>

#include "ness/error.hpp"

#include "host/cl/cl_error.hpp"
#include "host/launch/nn/nn_tuning.hpp"

namespace ness::host::nn {

const char* NnProfileName(NnProfile profile) { return profile == NnProfile::kGpu ? "gpu" : "cpu"; }

bool ParseNnProfile(const std::string& text, NnProfile* profile) {
  std::string lower;
  for (char ch : text) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (lower == "cpu") {
    *profile = NnProfile::kCpu;
  } else if (lower == "gpu") {
    *profile = NnProfile::kGpu;
  } else {
    return false;
  }
  return true;
}

const char* NnIsaName(NnIsa isa) {
  switch (isa) {
    case NnIsa::kAvx512:
      return "avx512";
    case NnIsa::kAvx2:
      return "avx2";
    case NnIsa::kGeneric:
      break;
  }
  return "generic";
}

bool ParseNnIsa(const std::string& text, NnIsa* isa) {
  std::string lower;
  for (char ch : text) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  for (NnIsa candidate : {NnIsa::kGeneric, NnIsa::kAvx2, NnIsa::kAvx512}) {
    if (lower == NnIsaName(candidate)) {
      *isa = candidate;
      return true;
    }
  }
  return false;
}

NnIsa NnIsaForDevice(const DeviceInfo& device) {
  const char* env = std::getenv("NESS_NN_ISA");
  if (env != nullptr && *env != '\0') {
    NnIsa isa;
    if (!ParseNnIsa(env, &isa)) {
      throw InvalidArgument(std::string("$NESS_NN_ISA is '") + env +
                            "': expected 'generic', 'avx2' or 'avx512'");
    }
    return isa;
  }
  if (device.native_float_width >= 16) return NnIsa::kAvx512;
  if (device.native_float_width == 8) return NnIsa::kAvx2;
  return NnIsa::kGeneric;
}

NnProfile NnProfileForDevice(const DeviceInfo& device, const std::string& profile_override) {
  std::string text = profile_override;
  std::string source = "profile override";
  if (text.empty()) {
    const char* env = std::getenv("NESS_NN_PROFILE");
    if (env != nullptr && *env != '\0') {
      text = env;
      source = "$NESS_NN_PROFILE";
    }
  }
  NnProfile profile = device.type == "GPU" ? NnProfile::kGpu : NnProfile::kCpu;
  if (!text.empty() && !ParseNnProfile(text, &profile)) {
    throw InvalidArgument(source + " is '" + text + "': expected 'cpu' or 'gpu'");
  }
  return profile;
}

NnTiles NnTiles::ForProfile(NnProfile profile, NnIsa isa) {
  NnTiles tiles;
  tiles.profile = profile;
  if (profile == NnProfile::kGpu) {
    // Many independent work-groups for the row split; the L2 chunk rule is a CPU rule.
    tiles.bwdw_min_items = 1024;
    tiles.bwdw_chunk_bytes = 0;
    return tiles;
  }
  // The member initialisers are AVX-512's. With 256-bit vectors (half a 16-channel block per
  // register, half as many registers) `ness tune` on an AVX2 EPYC picks Winograd work-items of 4
  // tiles and one block (docs/engine.md section 6); both classes run inference forwards by
  // F(4x4, 3x3), training passes by F(2x2, 3x3) (section 3). The generic class keeps every
  // private array small, F(2x2, 3x3)'s included.
  if (isa == NnIsa::kAvx2) {
    tiles.wino_tiles = 4;
    tiles.wino_pairs = 0;
  } else if (isa == NnIsa::kGeneric) {
    tiles.conv_owb = 4;
    tiles.wino_m = 2;
    tiles.wino_tiles = 2;
    tiles.wino_pairs = 0;
    tiles.wino_bwdw_tiles = 4;
    tiles.convt_bwd_owb = 4;
  }
  return tiles;
}

namespace {

// The tiles of NnTiles::ForDevice before $NESS_NN_WINO_M.
NnTiles StoredOrDefaultTiles(Runtime& rt, const std::string& profile_override) {
  const NnProfile profile = NnProfileForDevice(rt.info(), profile_override);
  // Tiles stored by `ness tune` (or an earlier automatic tune) for this device, when they are
  // of the chosen profile.
  const std::string path = TunedTilesPath(rt.cache().disk_dir());
  NnTiles tuned;
  if (LoadTunedTiles(path, rt.info(), &tuned) && tuned.profile == profile) return tuned;
  const NnTiles defaults = NnTiles::ForProfile(profile, NnIsaForDevice(rt.info()));
  const char* env = std::getenv("NESS_TUNE");
  const bool auto_tune_off = env != nullptr && std::string(env) == "off";
  // Only the device's own profile is tuned automatically: an override is an experiment.
  const NnProfile native = rt.info().type == "GPU" ? NnProfile::kGpu : NnProfile::kCpu;
  if (path.empty() || auto_tune_off || !profile_override.empty() || profile != native)
    return defaults;
  return AutoTuneTiles(rt, defaults, path);
}

}  // namespace

NnTiles NnTiles::ForDevice(Runtime& rt, const std::string& profile_override) {
  NnTiles tiles = StoredOrDefaultTiles(rt, profile_override);
  // After the store and the automatic tune, so that the same binary and cache can be timed with
  // either Winograd tile (docs/engine.md section 3) and the override never reaches the file.
  const char* env = std::getenv("NESS_NN_WINO_M");
  if (env != nullptr && *env != '\0') {
    const std::string text = env;
    if (text != "2" && text != "4")
      throw InvalidArgument("$NESS_NN_WINO_M is '" + text + "': expected '2' or '4'");
    tiles.wino_m = tiles.wino_train_m = text == "2" ? 2 : 4;
  }
  return tiles;
}

bool NnTiles::Check(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = "Invalid NnTiles: " + what;
    return false;
  };
  auto divides16 = [](int v) { return v == 1 || v == 2 || v == 4 || v == 8 || v == 16; };
  if (conv_owb < 1 || conv_owb > 16) return fail("conv_owb must be in [1, 16]");
  if (bwdw_icb != 1 && bwdw_icb != 2 && bwdw_icb != 4) return fail("bwdw_icb must be 1, 2 or 4");
  if (bwdw_min_items < 1) return fail("bwdw_min_items must be >= 1");
  if (bwdw_chunk_bytes < 0) return fail("bwdw_chunk_bytes must be >= 0");
  if (bwdw_max_partials < 1) return fail("bwdw_max_partials must be >= 1");
  if (wino_min_channels < 0) return fail("wino_min_channels must be >= 0");
  if (wino_m != 2 && wino_m != 4) return fail("wino_m must be 2 or 4");
  if (wino_train_m != 2 && wino_train_m != 4) return fail("wino_train_m must be 2 or 4");
  if (wino_tiles < 1 || wino_tiles > 16) return fail("wino_tiles must be in [1, 16]");
  if (wino_bwdw_tiles < 1 || wino_bwdw_tiles > 16)
    return fail("wino_bwdw_tiles must be in [1, 16]");
  if (wino_pairs != 0 && wino_pairs != 1) return fail("wino_pairs must be 0 or 1");
  if (wino_bwdw_chunk_bytes < 0) return fail("wino_bwdw_chunk_bytes must be >= 0");
  if (convt_owb < 1 || convt_owb > 8) return fail("convt_owb must be in [1, 8]");
  if (convt_bwd_owb < 1 || convt_bwd_owb > 16) return fail("convt_bwd_owb must be in [1, 16]");
  if (gpu_wpx < 1 || gpu_wpx > 16) return fail("gpu_wpx must be in [1, 16]");
  if (gpu_tile_w < gpu_wpx || gpu_tile_w > 256 || gpu_tile_w % gpu_wpx != 0)
    return fail("gpu_tile_w must be a multiple of gpu_wpx in [gpu_wpx, 256]");
  if (gpu_tile_h < 1 || gpu_tile_h > 64) return fail("gpu_tile_h must be in [1, 64]");
  if (gpu_woc != 4 && gpu_woc != 8 && gpu_woc != 16) return fail("gpu_woc must be 4, 8 or 16");
  if (!divides16(gpu_kc)) return fail("gpu_kc must be 1, 2, 4, 8 or 16");
  if (gpu_bwdw_pxg < 1 || gpu_bwdw_pxg > 256) return fail("gpu_bwdw_pxg must be in [1, 256]");
  if (gpu_bwdw_spx < 1 || gpu_bwdw_spx > 64) return fail("gpu_bwdw_spx must be in [1, 64]");
  if (!divides16(gpu_bwdw_kc)) return fail("gpu_bwdw_kc must be 1, 2, 4, 8 or 16");
  return true;
}

std::string NnTiles::ConvOptions() const {
  if (profile == NnProfile::kCpu) return "-DOWB=" + std::to_string(conv_owb);
  return "-DUSE_LOCAL=1 -DGTW=" + std::to_string(gpu_tile_w) +
         " -DGTH=" + std::to_string(gpu_tile_h) + " -DWPX=" + std::to_string(gpu_wpx) +
         " -DWOC=" + std::to_string(gpu_woc) + " -DKC=" + std::to_string(gpu_kc);
}

std::string NnTiles::BwdWeightsOptions() const {
  if (profile == NnProfile::kCpu) return "-DICB=" + std::to_string(bwdw_icb);
  return "-DUSE_LOCAL=1 -DPXG=" + std::to_string(gpu_bwdw_pxg) +
         " -DSPX=" + std::to_string(gpu_bwdw_spx) + " -DKCW=" + std::to_string(gpu_bwdw_kc) +
         " -DWOC=" + std::to_string(gpu_woc);
}

void NnContext::set_tiles(const NnTiles& tiles) {
  std::string error;
  if (!tiles.Check(&error)) throw InvalidArgument(error);
  tiles_ = tiles;
}

const cl::Buffer& NnContext::Scratch(size_t bytes) {
  if (bytes <= scratch_bytes_) return scratch_;
  if (scratch_bytes_ > 0) NESS_CL_CHECK(rt_.queue().finish(), "clFinish", "NnContext::Scratch");
  cl_int status = CL_SUCCESS;
  scratch_ = cl::Buffer(rt_.context(), CL_MEM_READ_WRITE, bytes, nullptr, &status);
  NESS_CL_CHECK(status, "clCreateBuffer", "NnContext::Scratch");
  scratch_bytes_ = bytes;
  return scratch_;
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

void NnContext::Run(cl::Kernel& kernel,
                    const cl::NDRange& global,
                    const cl::NDRange& local,
                    const char* where) {
  size_t items = 1;
  for (cl_uint d = 0; d < local.dimensions(); ++d) items *= local[d];
  size_t limit = 0;
  NESS_CL_CHECK(kernel.getWorkGroupInfo(rt_.device(), CL_KERNEL_WORK_GROUP_SIZE, &limit),
                "clGetKernelWorkGroupInfo",
                where);
  if (items > limit) {
    throw InvalidArgument(std::string(where) + ": work-group of " + std::to_string(items) +
                          " work-items exceeds this kernel's limit of " + std::to_string(limit) +
                          " on " + rt_.info().name + " (reduce the GPU-profile tiles)");
  }
  Launch(rt_.queue(), kernel, global, local, timer_);
}

}  // namespace ness::host::nn
