// SPDX-License-Identifier: MIT
// Public device API (ness/device.hpp) over the host runtime's enumeration and selection.
#include "ness/device.hpp"

#include "host/device_selection.hpp"

namespace ness {

std::vector<DeviceInfo> ListDevices() {
  std::vector<DeviceInfo> out;
  for (auto& d : host::EnumerateDevices()) out.push_back(d.info);
  return out;
}

DeviceInfo SelectDevice(const DeviceOptions& options) { return host::ResolveDevice(options).info; }

std::vector<DeviceInfo> SelectDevices(const DeviceOptions& options) {
  std::vector<DeviceInfo> out;
  for (auto& d : host::ResolveDevices(options)) out.push_back(d.info);
  return out;
}

DeviceOptions OptionsFor(const DeviceOptions& options, const DeviceInfo& device) {
  DeviceOptions one = options;
  one.device = std::to_string(device.index);
  return one;
}

}  // namespace ness
