// SPDX-License-Identifier: MIT
// What every NeSS U-Net launcher (host/launch/nn/*.hpp) needs: the runtime, an optional kernel
// timer, the tile sizes of the kernel profile chosen for the device (CPU: register tiles of
// 16 channels, no __local; engine.md section 6), and a cache of kernel objects so that a launch
// does not create a kernel. Not thread-safe: one NnContext per thread / queue.
#pragma once

#include <map>
#include <string>
#include <tuple>

#include "host/launch/launch_util.hpp"
#include "host/nn/tensor.hpp"
#include "host/runtime.hpp"

namespace ness::host::nn {

// Tile sizes, passed to the kernels as -D options. Defaults are those of the CPU profile.
struct NnTiles {
  int conv_owb = 16;        // conv3x3 fwd/bwd-data: output pixels per work-item (1..16)
  int bwdw_icb = 2;         // conv3x3 bwd-weights: input channels per work-item (1, 2 or 4)
  int bwdw_min_items = 96;  // conv3x3 / convT bwd-weights: minimum work-items (row split)
  // conv3x3 / convT bwd-weights: rows per chunk are also limited so that one chunk's input and
  // gradient rows (all channel blocks) fit this many bytes: the work-items of a chunk run one
  // after another and then reuse those rows from cache. 0: no limit.
  int bwdw_chunk_bytes = 1 << 21;
  // ... but never more partial elements than this (scratch memory bound).
  int bwdw_max_partials = 1 << 24;
  int convt_owb = 4;      // convT 2x2 fwd: input pixels per work-item (1..8)
  int convt_bwd_owb = 8;  // convT 2x2 bwd-data: input pixels per work-item (1..16)
  // Profile for the device (today the CPU profile everywhere; a GPU profile is future work).
  static NnTiles ForDevice(const Runtime& rt);
  bool Check(std::string* error) const;
};

class NnContext {
 public:
  explicit NnContext(Runtime& rt, KernelTimer* timer = nullptr)
      : rt_(rt), timer_(timer), tiles_(NnTiles::ForDevice(rt)) {}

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
  // Enqueues (no synchronisation) and records the launch in the timer if one is set.
  void Run(cl::Kernel& kernel, const cl::NDRange& global);

 private:
  Runtime& rt_;
  KernelTimer* timer_;
  NnTiles tiles_;
  std::map<std::tuple<std::string, std::string, int, std::string>, cl::Kernel> kernels_;
};

}  // namespace ness::host::nn
