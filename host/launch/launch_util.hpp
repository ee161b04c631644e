// SPDX-License-Identifier: MIT
// The helpers every kernel launcher uses: global sizes rounded up to the work-group size,
// typed argument setting with the argument index in errors, one Launch() that names the kernel
// in every error, and KernelTimer, which sums device time per kernel name from profiling events.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "host/buffer.hpp"
#include "host/cl/cl_error.hpp"
#include "host/cl/opencl.hpp"

namespace ness::host {

inline size_t RoundUp(size_t n, size_t multiple) {
  return (n + multiple - 1) / multiple * multiple;
}

inline std::string KernelName(const cl::Kernel& kernel) {
  std::string name;
  kernel.getInfo(CL_KERNEL_FUNCTION_NAME, &name);
  while (!name.empty() && name.back() == '\0') name.pop_back();
  return name;
}

namespace internal {
template <typename T>
void SetOne(cl::Kernel& kernel, cl_uint index, const T& value) {
  NESS_CL_CHECK(kernel.setArg(index, value),
                "clSetKernelArg",
                KernelName(kernel) + " argument " + std::to_string(index));
}
template <typename T>
void SetOne(cl::Kernel& kernel, cl_uint index, const DeviceBuffer<T>& value) {
  SetOne(kernel, index, value.buffer());
}
// One value, one kernel argument. A type that stands for several arguments (host::nn::TensorView:
// buffer, offset, image stride) overloads SetArg in its own namespace; SetArgs finds it by
// argument-dependent lookup.
template <typename T>
void SetArg(cl::Kernel& kernel, cl_uint* index, const T& value) {
  SetOne(kernel, (*index)++, value);
}
}  // namespace internal

// kernel(args...) in order; DeviceBuffer<T> arguments pass their cl::Buffer, and a type with its
// own SetArg (see above) passes its several arguments.
template <typename... Args>
void SetArgs(cl::Kernel& kernel, const Args&... args) {
  cl_uint index = 0;
  using internal::SetArg;
  (SetArg(kernel, &index, args), ...);
}

// Sums profiled device time per kernel name. Not thread-safe.
class KernelTimer {
 public:
  void Add(const std::string& name, const cl::Event& event) { pending_.emplace_back(name, event); }
  // Waits for the recorded events; returns milliseconds per kernel name (sorted by name).
  std::map<std::string, double> Collect();
  // "name: 12.3 ms (4 launches)" lines.
  std::string Report();

 private:
  std::vector<std::pair<std::string, cl::Event>> pending_;
  std::map<std::string, double> total_ms_;
  std::map<std::string, int> launches_;
};

// Enqueues an NDRange launch. local = cl::NullRange lets the driver choose. When timer is
// given, the launch's profiling event is recorded under the kernel's name.
void Launch(cl::CommandQueue& queue,
            cl::Kernel& kernel,
            const cl::NDRange& global,
            const cl::NDRange& local = cl::NullRange,
            KernelTimer* timer = nullptr);

// The local size for 2-D kernels whose work-items each do a large block of work: on a CPU one
// work-item per work-group, so that PoCL spreads the work-groups over all its threads (with
// NULL it may put a whole small grid into one work-group, which one thread runs:
// docs/engine.md section 1.2a); elsewhere the driver's choice.
inline cl::NDRange OneItemGroupsOnCpu(bool is_cpu) {
  return is_cpu ? cl::NDRange(1, 1) : cl::NullRange;
}

// Device time of a completed event in milliseconds (queue needs CL_QUEUE_PROFILING_ENABLE).
double EventMilliseconds(const cl::Event& event);

}  // namespace ness::host
