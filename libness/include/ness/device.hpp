// SPDX-License-Identifier: MIT
// Choosing the OpenCL device that ness runs its kernels on.
// Selection order: DeviceOptions::device, else $NESS_DEVICE, else the first GPU, else the first
// PoCL CPU device, else the first device found.
#pragma once

#include <string>
#include <vector>

#include "ness/device_info.hpp"

namespace ness {

// Lists every OpenCL device of every platform. Returns an empty list when no ICD is installed.
std::vector<DeviceInfo> ListDevices();

// Resolves the options against the devices present. Throws InvalidArgument, listing every
// device, when the request matches nothing.
DeviceInfo SelectDevice(const DeviceOptions& options);

// Describe(DeviceInfo): ness/device_info.hpp.

}  // namespace ness
