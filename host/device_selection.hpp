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
// devices when nothing matches or when the request is a device list, or DeviceError when no
// OpenCL device exists at all.
FoundDevice ResolveDevice(const DeviceOptions& options);

// True for a request naming several devices: "all" (any case) or one with a comma.
bool IsDeviceList(const std::string& request);

// Resolves a device list: "all" gives every device in index order; "a,b,..." each entry as
// ResolveDevice does (an entry may repeat: several runtimes on one device), at most
// kMaxDeviceListEntries; anything else the one device ResolveDevice gives. Throws
// InvalidArgument for an empty entry, 'all' inside a list, or an entry matching nothing.
std::vector<FoundDevice> ResolveDevices(const DeviceOptions& options);

}  // namespace ness::host
