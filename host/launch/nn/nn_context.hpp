// SPDX-License-Identifier: MIT
// What every NeSS U-Net launcher (host/launch/nn/*.hpp) needs: the runtime, an optional kernel
// timer, the tile sizes of the kernel profile chosen for the device (CPU: register tiles of
// 16 channels, no __local; docs/engine.md section 6), and a cache of kernel objects so that a
// launch does not create a kernel. Not thread-safe: one NnContext per thread / queue.
#pragma once

#include <map>
#include <string>
#include <tuple>

#include "host/launch/launch_util.hpp"
#include "host/nn/tensor.hpp"
#include "host/runtime.hpp"

namespace ness::host::nn {

// The two kernel profiles of one source (docs/engine.md sections 3 and 4). kCpu: one
// work-item = one register tile (float16 over the channel block), no __local, no barriers.
// kGpu: conv3x3 fwd / bwd-data / bwd-weights as work-group tiles staged in __local memory with
// barriers (-DUSE_LOCAL=1); the other kernels are shared. Same tensor and weight layouts (the
// channel block stays 16 on both: see ARCHITECTURE.md), so the profile never changes results
// beyond rounding.
enum class NnProfile { kCpu, kGpu };
const char* NnProfileName(NnProfile profile);  // "cpu" / "gpu"
// "cpu" / "gpu" (case-insensitive) -> *profile; false for anything else.
bool ParseNnProfile(const std::string& text, NnProfile* profile);

// The CPU vector class the CPU profile's default tiles are chosen for, from the device's
// native float vector width (docs/engine.md section 6): 16 lanes kAvx512, 8 lanes kAvx2 (any
// 256-bit ISA), anything else kGeneric (small register tiles that never spill badly).
enum class NnIsa { kGeneric, kAvx2, kAvx512 };
const char* NnIsaName(NnIsa isa);  // "generic" / "avx2" / "avx512"
// "generic" / "avx2" / "avx512" (case-insensitive) -> *isa; false for anything else.
bool ParseNnIsa(const std::string& text, NnIsa* isa);
// $NESS_NN_ISA when set and not empty (throws InvalidArgument for an unknown value), else by
// device.native_float_width.
NnIsa NnIsaForDevice(const DeviceInfo& device);
// `profile_override` ("cpu" / "gpu") if not empty, else $NESS_NN_PROFILE if set and not empty,
// else kGpu for GPU devices and kCpu otherwise. Throws InvalidArgument for an unknown value,
// naming where it came from.
NnProfile NnProfileForDevice(const DeviceInfo& device, const std::string& profile_override = "");

// Tile sizes, passed to the kernels as -D options. The member initialisers are the CPU
// profile's defaults for AVX-512 (where they were tuned); ForProfile gives those of every class.
struct NnTiles {
  NnProfile profile = NnProfile::kCpu;
  int conv_owb = 16;  // conv3x3 fwd/bwd-data: output pixels per work-item (1..16)
  // conv3x3 fwd/bwd-data by Winograd F(wino_m x wino_m, 3x3) (CPU profile only) when the layer
  // has at least this many input channels, and bwd-weights by F(3x3, 2x2) likewise (also CPU
  // only); 0: never. wino_m: the output tile, 2 or 4, of inference forwards; wino_train_m: that
  // of the training passes (Conv3x3Forward with `training`, Conv3x3BackwardData). F(4x4)
  // rounds differently from F(2x2) ($NESS_NN_WINO_M overrides both, see ForDevice; docs/engine.md
  // section 3 gives why training keeps F(2x2)). wino_tiles: output tiles per fwd work-item;
  // wino_bwdw_tiles: tiles per bwd-weights segment (both 1..16); wino_bwdw_chunk_bytes:
  // bwdw_chunk_bytes for the Winograd bwd-weights (fewer, larger chunks: its work-items keep
  // their sums in private memory).
  int wino_min_channels = 16;
  int wino_m = 4;
  int wino_train_m = 2;
  int wino_tiles = 6;
  int wino_pairs = 1;  // 1: a fwd work-item computes two output blocks (0: one)
  int wino_bwdw_tiles = 8;
  int wino_bwdw_chunk_bytes = 1 << 23;
  int bwdw_icb = 2;  // conv3x3 bwd-weights: input channels per work-item (1, 2 or 4)
  // conv3x3 / convT bwd-weights: minimum work-items (row split); in the GPU profile, minimum
  // work-groups of the conv3x3 bwd-weights kernel.
  int bwdw_min_items = 96;
  // conv3x3 / convT bwd-weights: rows per chunk are also limited so that one chunk's input and
  // gradient rows (all channel blocks) fit this many bytes: the work-items of a chunk run one
  // after another and then reuse those rows from cache. 0: no limit.
  int bwdw_chunk_bytes = 1 << 21;
  // ... but never more partial elements than this (scratch memory bound).
  int bwdw_max_partials = 1 << 24;
  int convt_owb = 4;      // convT 2x2 fwd: input pixels per work-item (1..8)
  int convt_bwd_owb = 8;  // convT 2x2 bwd-data: input pixels per work-item (1..16)

  // GPU profile (profile == kGpu) only; kernels/nn/conv3x3.cl documents the mapping.
  // conv3x3 fwd / bwd-data: work-group output tile gpu_tile_w x gpu_tile_h pixels of one
  // 16-channel block; a work-item gpu_wpx pixels x gpu_woc channels; gpu_kc input channels
  // staged per barrier. Local size (tile_w/wpx, tile_h, 16/woc).
  int gpu_tile_w = 32;
  int gpu_tile_h = 4;
  int gpu_wpx = 4;
  int gpu_woc = 4;  // 4, 8 or 16 (also used by bwd-weights)
  int gpu_kc = 8;   // 1, 2, 4, 8 or 16
  // conv3x3 bwd-weights: gpu_bwdw_pxg pixel lanes x 16/gpu_woc x gpu_bwdw_kc channels per
  // work-group, row segments of pxg*spx pixels staged per barrier.
  int gpu_bwdw_pxg = 8;
  int gpu_bwdw_spx = 4;
  int gpu_bwdw_kc = 4;  // 1, 2, 4, 8 or 16

  // The defaults of a profile; `isa` picks the CPU profile's register tiles (ignored by kGpu).
  static NnTiles ForProfile(NnProfile profile, NnIsa isa = NnIsa::kAvx512);
  // The tiles for the device: the profile of NnProfileForDevice, then the tiles stored for
  // this device next to the program cache (nn_tuning.hpp: by `ness tune` or an earlier automatic
  // tune) if they are of that profile. Without stored tiles, and unless a profile override is
  // given, the disk cache is off or $NESS_TUNE is "off", a quick automatic tune runs once
  // (AutoTuneTiles) and stores its winners; otherwise the defaults of the profile and the
  // device's NnIsa. Last, $NESS_NN_WINO_M ("2" or "4", when set and not empty) replaces wino_m
  // and wino_train_m whatever the tiles came from (an experiment: it is never stored); any
  // other value throws InvalidArgument.
  static NnTiles ForDevice(Runtime& rt, const std::string& profile_override = "");
  bool Check(std::string* error) const;
  // The -D options of the conv3x3 fwd/bwd-data and bwd-weights kernels for this profile.
  std::string ConvOptions() const;
  std::string BwdWeightsOptions() const;
};

// What a backward-weights launcher writes: the canonical weight gradient and bias gradient
// (overwritten), and the scratch span of its row-split partials (see each launcher's
// ...BackwardWeightsScratchCount).
struct WeightGradients {
  SpanView dweights;
  SpanView dbias;
  SpanView scratch;
};

class NnContext {
 public:
  explicit NnContext(Runtime& rt, KernelTimer* timer = nullptr)
      : rt_(rt), timer_(timer), tiles_(NnTiles::ForDevice(rt)) {}
  // With given tiles (no lookup, no automatic tune); throws InvalidArgument when tiles.Check
  // fails.
  NnContext(Runtime& rt, const NnTiles& tiles) : rt_(rt), timer_(nullptr) { set_tiles(tiles); }

  Runtime& rt() { return rt_; }
  cl::CommandQueue& queue() { return rt_.queue(); }
  KernelTimer* timer() const { return timer_; }
  void set_timer(KernelTimer* timer) { timer_ = timer; }
  const NnTiles& tiles() const { return tiles_; }
  // Throws InvalidArgument when tiles.Check fails.
  void set_tiles(const NnTiles& tiles);

  // The kernel `name` of kernels/nn/<file> built with `options` + "-DREAL=<real>", cached.
  cl::Kernel& Kernel(const std::string& file,
                     const std::string& name,
                     Real real,
                     const std::string& options = "");
  // A device buffer of at least `bytes` for transient data of one launch sequence (the
  // Winograd weights), owned by the context and shared by all launchers: the queue is in order,
  // so one user's kernels finish before the next user's start. Growing waits for the queue.
  const cl::Buffer& Scratch(size_t bytes);
  size_t scratch_bytes() const { return scratch_bytes_; }

  // Enqueues (no synchronisation) and records the launch in the timer if one is set.
  void Run(cl::Kernel& kernel, const cl::NDRange& global);
  // The same with an explicit local size (the GPU profile's work-groups); throws
  // InvalidArgument naming `where` when the work-group exceeds the kernel's limit.
  void Run(cl::Kernel& kernel,
           const cl::NDRange& global,
           const cl::NDRange& local,
           const char* where);

 private:
  Runtime& rt_;
  KernelTimer* timer_;
  NnTiles tiles_;
  cl::Buffer scratch_;
  size_t scratch_bytes_ = 0;
  std::map<std::tuple<std::string, std::string, int, std::string>, cl::Kernel> kernels_;
};

}  // namespace ness::host::nn
