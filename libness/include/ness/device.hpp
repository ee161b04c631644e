// SPDX-License-Identifier: MIT
// Choosing the OpenCL device that ness runs its kernels on.
// Selection order: DeviceOptions::device, else $NESS_DEVICE, else the first GPU, else the first
// PoCL CPU device, else the first device found.
#pragma once

#include <string>
#include <vector>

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
};

// Lists every OpenCL device of every platform. Returns an empty list when no ICD is installed.
std::vector<DeviceInfo> ListDevices();

struct DeviceOptions {
  // A global device index ("0", "1", ...) or a case-insensitive substring of the device or
  // platform name ("pocl", "nvidia", "pthread"). Empty: $NESS_DEVICE, then the default rule.
  std::string device;
  // Directory holding the kernels/*.cl tree to load at run time instead of the sources embedded
  // in the binary (kernel development). Empty: $NESS_KERNEL_DIR, then the embedded sources.
  std::string kernel_dir;

  // Returns false and fills *error when an option is invalid.
  bool Check(std::string* error) const;
};

// Resolves the options against the devices present. Throws InvalidArgument, listing every
// device, when the request matches nothing.
DeviceInfo SelectDevice(const DeviceOptions& options);

// A one-line human description: "#0 pthread-skylake... (CPU, Portable Computing Language, ...)".
std::string Describe(const DeviceInfo& device);

}  // namespace ness
