// SPDX-License-Identifier: MIT
// Enumerating OpenCL platforms and devices and resolving ness::DeviceOptions to one cl::Device.
// Indices are global over all platforms, in the ICD loader's order.
#pragma once

#include <string>
#include <vector>

#include "ness/device_info.hpp"

#include "host/cl/opencl.hpp"

namespace ness::host {

struct FoundDevice {
  DeviceInfo info;
  cl::Device device;
};

// Every device of every platform; empty when there is no platform (never throws for that).
std::vector<FoundDevice> EnumerateDevices();

// Resolves options.device (or $NESS_DEVICE) to a device; throws InvalidArgument listing the
// devices when nothing matches, or DeviceError when no OpenCL device exists at all.
FoundDevice ResolveDevice(const DeviceOptions& options);

}  // namespace ness::host
