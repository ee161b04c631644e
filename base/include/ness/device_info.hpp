// SPDX-License-Identifier: MIT
// The device types every layer shares: what an OpenCL device is (DeviceInfo) and how the caller
// asks for one (DeviceOptions). The host runtime resolves them; ness/device.hpp lists and selects.
#pragma once

#include <sstream>
#include <string>

namespace ness {

// One OpenCL device as seen by ness. `index` is the global index used by --device.
struct DeviceInfo {
  int index = 0;
  int platform_index = 0;
  std::string platform_name;
  std::string platform_version;
  std::string name;
  std::string vendor;
  std::string driver_version;
  std::string type;  // "GPU", "CPU", "ACCELERATOR" or "OTHER".
  int compute_units = 0;
  long long global_memory_bytes = 0;
  long long max_alloc_bytes = 0;  // CL_DEVICE_MAX_MEM_ALLOC_SIZE: the largest single buffer
  // CL_DEVICE_NATIVE_VECTOR_WIDTH_FLOAT: floats in the widest native vector register (PoCL on
  // x86: 16 with AVX-512, 8 with AVX2, 4 with SSE); 0 when the driver does not say.
  int native_float_width = 0;
};

// The most entries of a device list (DeviceOptions::device "0,1,..."; SelectDevices).
constexpr int kMaxDeviceListEntries = 64;

struct DeviceOptions {
  // A global device index ("0", "1", ...) or a case-insensitive substring of the device or
  // platform name ("pocl", "nvidia", "pthread"). Empty: $NESS_DEVICE, then the default rule.
  // Where several devices are used (SelectDevices, `ness extract`): also "all" (every device)
  // or a comma-separated list of such entries ("0,1"; an entry may repeat, docs/extraction.md
  // section Several devices); elsewhere a list is refused.
  std::string device;
  // Directory holding the kernels/*.cl tree to load at run time instead of the sources embedded
  // in the binary (kernel development). Empty: $NESS_KERNEL_DIR, then the embedded sources.
  std::string kernel_dir;

  // Returns false and fills *error when an option is invalid.
  bool Check(std::string* error) const {
    if (device.find('\n') != std::string::npos) {
      if (error) *error = "Invalid DeviceOptions::device: contains a newline";
      return false;
    }
    return true;
  }
};

// A one-line human description: "#0 pthread-skylake... (CPU, Portable Computing Language, ...)".
inline std::string Describe(const DeviceInfo& d) {
  std::ostringstream out;
  out << "#" << d.index << " " << d.name << " (" << d.type << ", " << d.compute_units
      << " compute units, " << (d.global_memory_bytes >> 20) << " MiB; platform "
      << d.platform_index << " " << d.platform_name << ", driver " << d.driver_version << ")";
  return out.str();
}

}  // namespace ness
