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
// device, when the request matches nothing, and for a device list ("all", "0,1"): use
// SelectDevices.
DeviceInfo SelectDevice(const DeviceOptions& options);

// The devices of a device list (DeviceOptions::device "all" or "0,1", docs/extraction.md
// section Several devices), in the order given, repeats kept; one device for any other request.
// Throws InvalidArgument for an empty entry, 'all' inside a list, more than
// kMaxDeviceListEntries entries or an entry matching nothing (listing the devices).
std::vector<DeviceInfo> SelectDevices(const DeviceOptions& options);

// The options of one device of SelectDevices: `options` with device = its global index.
DeviceOptions OptionsFor(const DeviceOptions& options, const DeviceInfo& device);

// Describe(DeviceInfo): ness/device_info.hpp.

}  // namespace ness
