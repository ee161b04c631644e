// SPDX-License-Identifier: MIT
// Public device API (ness/device.hpp) over the host runtime's enumeration and selection.
#include "ness/device.hpp"

#include <sstream>

#include "host/device_selection.hpp"

namespace ness {

bool DeviceOptions::Check(std::string* error) const {
  if (device.find('\n') != std::string::npos) {
    if (error) *error = "Invalid DeviceOptions::device: contains a newline";
    return false;
  }
  return true;
}

std::vector<DeviceInfo> ListDevices() {
  std::vector<DeviceInfo> out;
  for (auto& d : host::EnumerateDevices()) out.push_back(d.info);
  return out;
}

DeviceInfo SelectDevice(const DeviceOptions& options) { return host::ResolveDevice(options).info; }

std::string Describe(const DeviceInfo& d) {
  std::ostringstream out;
  out << "#" << d.index << " " << d.name << " (" << d.type << ", " << d.compute_units
      << " compute units, " << (d.global_memory_bytes >> 20) << " MiB; platform "
      << d.platform_index << " " << d.platform_name << ", driver " << d.driver_version << ")";
  return out.str();
}

}  // namespace ness
