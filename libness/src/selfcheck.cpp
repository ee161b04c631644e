// SPDX-License-Identifier: MIT
// Builds all embedded programs with default options and checks one kernel's numbers.
#include "ness/selfcheck.hpp"

#include <chrono>
#include <cmath>
#include <cstdint>
#include <sstream>

#include "host/buffer.hpp"
#include "host/kernel_registry.hpp"
#include "host/launch/launch_util.hpp"
#include "host/runtime.hpp"

namespace ness {

SelfCheckReport RunSelfCheck(const DeviceOptions& options) {
  SelfCheckReport report;
  auto rt = host::Runtime::Create(options);
  report.device = rt->info();
  report.cache_dir = rt->cache().disk_dir();
  const auto start = std::chrono::steady_clock::now();
  for (const auto& name : host::ListKernelPrograms()) {
    rt->GetProgram(name);
    report.programs.push_back(name);
  }
  report.build_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto stats = rt->cache().stats();
  report.compiled = stats.compiled;
  report.disk_hits = stats.disk_hits;

  const int n = 1000003;  // not a multiple of any work-group size
  std::vector<float> x(n);
  for (int i = 0; i < n; ++i)
    x[i] = static_cast<float>((int64_t(i) * 7919) % 1000) / 1000.0f - 0.5f;
  host::DeviceBuffer<float> x_dev(rt->context(), n);
  host::DeviceBuffer<float> y_dev(rt->context(), n);
  x_dev.Write(rt->queue(), x);
  cl::Kernel kernel = rt->GetKernel("common/selfcheck.cl", "selfcheck_axpb");
  const float a = 3.0f;
  const float b = -0.25f;
  host::SetArgs(kernel, x_dev, y_dev, a, b, n);
  host::Launch(rt->queue(), kernel, cl::NDRange(host::RoundUp(n, 64)), cl::NDRange(64));
  const auto y = y_dev.ToHost(rt->queue());
  for (int i = 0; i < n; ++i) {
    const double expected = static_cast<double>(a) * x[i] + b;
    report.max_abs_error = std::max(report.max_abs_error, std::abs(expected - y[i]));
  }
  report.passed = report.max_abs_error < 1e-6;
  return report;
}

std::string SelfCheckReport::Summary() const {
  std::ostringstream out;
  out << "device: " << Describe(device) << "\n"
      << "programs: " << programs.size() << " built in " << build_seconds << " s (" << compiled
      << " compiled from source, " << disk_hits << " from the disk cache "
      << (cache_dir.empty() ? std::string("(off)") : cache_dir) << ")\n"
      << "self-check kernel: max abs error " << max_abs_error << " -> "
      << (passed ? "PASSED" : "FAILED") << "\n";
  return out.str();
}

}  // namespace ness
