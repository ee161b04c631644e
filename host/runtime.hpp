// SPDX-License-Identifier: MIT
// One opened OpenCL device: context, an in-order profiling queue, and program/kernel lookup
// through the ProgramCache. Threading contract: a Runtime may be shared between threads for
// GetKernel (the cache is locked), but its queue() is owned by one thread at a time; code that
// needs parallel submission creates its own queue on context().
#pragma once

#include <memory>
#include <string>

#include "ness/device_info.hpp"

#include "host/cl/opencl.hpp"
#include "host/program_cache.hpp"

namespace ness::host {

class Runtime {
 public:
  // Opens the device the options select (see ness/device.hpp). cache_dir: the disk cache,
  // default ProgramCache::DefaultDiskDir().
  static std::shared_ptr<Runtime> Create(const DeviceOptions& options);
  static std::shared_ptr<Runtime> Create(const DeviceOptions& options,
                                         const std::string& cache_dir);

  const DeviceInfo& info() const { return info_; }
  const cl::Context& context() const { return context_; }
  const cl::Device& device() const { return device_; }
  cl::CommandQueue& queue() { return queue_; }
  ProgramCache& cache() { return *cache_; }
  const ProgramCache& cache() const { return *cache_; }
  const std::string& kernel_dir() const { return kernel_dir_; }
  bool is_cpu() const { return info_.type == "CPU"; }

  // The program built from kernels/<file> with `options` (-D ...), from the cache if possible.
  cl::Program GetProgram(const std::string& file, const std::string& options = "");
  // A fresh kernel object (kernels are not thread-safe: keep one per user).
  cl::Kernel GetKernel(const std::string& file,
                       const std::string& kernel_name,
                       const std::string& options = "");

  // Blocks until the queue is empty; throws DeviceError on failure.
  void Finish();

 private:
  Runtime() = default;
  DeviceInfo info_;
  cl::Device device_;
  cl::Context context_;
  cl::CommandQueue queue_;
  std::unique_ptr<ProgramCache> cache_;
  std::string kernel_dir_;
};

}  // namespace ness::host
