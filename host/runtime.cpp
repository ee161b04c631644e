// SPDX-License-Identifier: MIT
// Opening a device and fetching programs and kernels.
#include "host/runtime.hpp"

#include "host/cl/cl_error.hpp"
#include "host/device_selection.hpp"

namespace ness::host {

std::shared_ptr<Runtime> Runtime::Create(const DeviceOptions& options) {
  return Create(options, ProgramCache::DefaultDiskDir());
}

std::shared_ptr<Runtime> Runtime::Create(const DeviceOptions& options,
                                         const std::string& cache_dir) {
  FoundDevice found = ResolveDevice(options);
  std::shared_ptr<Runtime> rt(new Runtime());
  rt->info_ = found.info;
  rt->device_ = found.device;
  rt->kernel_dir_ = options.kernel_dir;
  cl_int status = CL_SUCCESS;
  rt->context_ = cl::Context(rt->device_, nullptr, nullptr, nullptr, &status);
  NESS_CL_CHECK(status, "clCreateContext", found.info.name);
  rt->queue_ = cl::CommandQueue(rt->context_, rt->device_, CL_QUEUE_PROFILING_ENABLE, &status);
  NESS_CL_CHECK(status, "clCreateCommandQueue", found.info.name);
  rt->cache_ = std::make_unique<ProgramCache>(cache_dir);
  return rt;
}

cl::Program Runtime::GetProgram(const std::string& file, const std::string& options) {
  return cache_->Get(context_, device_, LoadKernelSource(file, kernel_dir_), options);
}

cl::Kernel Runtime::GetKernel(const std::string& file,
                              const std::string& kernel_name,
                              const std::string& options) {
  cl::Program program = GetProgram(file, options);
  cl_int status = CL_SUCCESS;
  cl::Kernel kernel(program, kernel_name.c_str(), &status);
  NESS_CL_CHECK(status, "clCreateKernel", file + ":" + kernel_name);
  return kernel;
}

void Runtime::Finish() { NESS_CL_CHECK(queue_.finish(), "clFinish", info_.name); }

}  // namespace ness::host
