// SPDX-License-Identifier: MIT
// Launch and profiling helpers.
#include "host/launch/launch_util.hpp"

#include <sstream>

namespace ness::host {

void Launch(cl::CommandQueue& queue,
            cl::Kernel& kernel,
            const cl::NDRange& global,
            const cl::NDRange& local,
            KernelTimer* timer) {
  cl::Event event;
  const cl_int status = queue.enqueueNDRangeKernel(
      kernel, cl::NullRange, global, local, nullptr, timer ? &event : nullptr);
  NESS_CL_CHECK(status, "clEnqueueNDRangeKernel", KernelName(kernel));
  if (timer != nullptr) timer->Add(KernelName(kernel), event);
}

double EventMilliseconds(const cl::Event& event) {
  NESS_CL_CHECK(event.wait(), "clWaitForEvents", "");
  cl_ulong start = 0;
  cl_ulong end = 0;
  NESS_CL_CHECK(
      event.getProfilingInfo(CL_PROFILING_COMMAND_START, &start), "clGetEventProfilingInfo", "");
  NESS_CL_CHECK(
      event.getProfilingInfo(CL_PROFILING_COMMAND_END, &end), "clGetEventProfilingInfo", "");
  return static_cast<double>(end - start) * 1e-6;
}

std::map<std::string, double> KernelTimer::Collect() {
  for (const auto& [name, event] : pending_) {
    total_ms_[name] += EventMilliseconds(event);
    ++launches_[name];
  }
  pending_.clear();
  return total_ms_;
}

std::string KernelTimer::Report() {
  Collect();
  std::ostringstream out;
  for (const auto& [name, ms] : total_ms_) {
    out << name << ": " << ms << " ms (" << launches_[name] << " launches)\n";
  }
  return out.str();
}

}  // namespace ness::host
