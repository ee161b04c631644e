// SPDX-License-Identifier: MIT
// Two-level cache of built OpenCL programs.
//
// 1. In process: keyed by (cl_context, cl_device_id, source SHA-256, build options).
// 2. On disk, in DiskDir(): one file per program, named sha256(key).bin, where key is
//      "ness-program-cache-v1\0<source sha256>\0<options>\0<device name>\0<driver version>\0
//       <platform version>"
//    File layout (little-endian): "NESSPRG1", u64 key length, key, u64 binary length, binary,
//    64 hex chars of sha256(binary). Entries are written to a temporary file and renamed, so a
//    reader never sees a partial file. An entry that is truncated, corrupt, written for another
//    key, or rejected by the driver is rebuilt from source and rewritten: never fatal. Any disk
//    failure only logs one line to stderr and falls back to compiling.
// Place: $NESS_CL_CACHE_DIR; "off" disables the disk level; default
// $XDG_CACHE_HOME/ness/opencl or ~/.cache/ness/opencl. Thread-safe.
#pragma once

#include <map>
#include <mutex>
#include <string>
#include <tuple>

#include "host/cl/opencl.hpp"
#include "host/kernel_registry.hpp"

namespace ness::host {

class ProgramCache {
 public:
  struct Stats {
    int memory_hits = 0;
    int disk_hits = 0;
    int compiled = 0;       // programs built from source
    int disk_rejected = 0;  // disk entries found unusable and rebuilt
    int disk_writes = 0;
  };

  // disk_dir empty: no disk level.
  explicit ProgramCache(std::string disk_dir);

  // $NESS_CL_CACHE_DIR ("off" -> ""), else the XDG default.
  static std::string DefaultDiskDir();

  // A built program for this device; throws BuildError (with the full log) when the source does
  // not build.
  cl::Program Get(const cl::Context& context,
                  const cl::Device& device,
                  const KernelSource& source,
                  const std::string& options);

  Stats stats() const;
  const std::string& disk_dir() const { return disk_dir_; }
  // The path of the disk entry for these arguments (for tests and diagnostics).
  std::string DiskPath(const cl::Device& device,
                       const KernelSource& source,
                       const std::string& options) const;

 private:
  using MemoryKey = std::tuple<cl_context, cl_device_id, std::string, std::string>;
  bool LoadFromDisk(const cl::Context& context,
                    const cl::Device& device,
                    const std::string& key,
                    const std::string& path,
                    const std::string& options,
                    cl::Program* program);
  void StoreToDisk(const cl::Program& program, const std::string& key, const std::string& path);

  std::string disk_dir_;
  mutable std::mutex mutex_;
  std::map<MemoryKey, cl::Program> memory_;
  Stats stats_;
};

// Builds `source` for `device` from text; throws BuildError carrying file, options and log.
cl::Program BuildFromSource(const cl::Context& context,
                            const cl::Device& device,
                            const KernelSource& source,
                            const std::string& options);

// The compiler's build log of `program` for `device` (warnings of a successful build too).
std::string ProgramBuildLog(const cl::Program& program, const cl::Device& device);

}  // namespace ness::host
