// SPDX-License-Identifier: MIT
// Device enumeration and selection: by global index, by case-insensitive substring of the device
// or platform name, or by default (first GPU, else first PoCL CPU device, else the first device).
#include "host/device_selection.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <sstream>

#include "ness/error.hpp"

#include "host/cl/cl_error.hpp"

namespace ness::host {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string Trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return "";
  return s.substr(begin, s.find_last_not_of(" \t\r\n") - begin + 1);
}

std::string TypeName(cl_device_type type) {
  if (type & CL_DEVICE_TYPE_GPU) return "GPU";
  if (type & CL_DEVICE_TYPE_CPU) return "CPU";
  if (type & CL_DEVICE_TYPE_ACCELERATOR) return "ACCELERATOR";
  return "OTHER";
}

bool IsIndex(const std::string& s) {
  return !s.empty() &&
         std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

std::string DeviceList(const std::vector<FoundDevice>& devices) {
  std::ostringstream out;
  for (const auto& d : devices) out << "\n  " << Describe(d.info);
  return out.str();
}

}  // namespace

std::vector<FoundDevice> EnumerateDevices() {
  std::vector<cl::Platform> platforms;
  const cl_int status = cl::Platform::get(&platforms);
  if (status != CL_SUCCESS) return {};  // CL_PLATFORM_NOT_FOUND_KHR: no ICD installed.
  std::vector<FoundDevice> found;
  for (size_t p = 0; p < platforms.size(); ++p) {
    std::vector<cl::Device> devices;
    if (platforms[p].getDevices(CL_DEVICE_TYPE_ALL, &devices) != CL_SUCCESS) continue;
    for (auto& device : devices) {
      FoundDevice f;
      f.device = device;
      f.info.index = static_cast<int>(found.size());
      f.info.platform_index = static_cast<int>(p);
      f.info.platform_name = Trim(platforms[p].getInfo<CL_PLATFORM_NAME>());
      f.info.platform_version = Trim(platforms[p].getInfo<CL_PLATFORM_VERSION>());
      f.info.name = Trim(device.getInfo<CL_DEVICE_NAME>());
      f.info.vendor = Trim(device.getInfo<CL_DEVICE_VENDOR>());
      f.info.driver_version = Trim(device.getInfo<CL_DRIVER_VERSION>());
      f.info.type = TypeName(device.getInfo<CL_DEVICE_TYPE>());
      f.info.compute_units = static_cast<int>(device.getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>());
      f.info.global_memory_bytes =
          static_cast<long long>(device.getInfo<CL_DEVICE_GLOBAL_MEM_SIZE>());
      f.info.max_alloc_bytes =
          static_cast<long long>(device.getInfo<CL_DEVICE_MAX_MEM_ALLOC_SIZE>());
      f.info.native_float_width =
          static_cast<int>(device.getInfo<CL_DEVICE_NATIVE_VECTOR_WIDTH_FLOAT>());
      found.push_back(std::move(f));
    }
  }
  return found;
}

namespace {

// The request of `options`: DeviceOptions::device, else $NESS_DEVICE (trimmed), and where it
// came from, for messages.
std::string RequestOf(const DeviceOptions& options, std::string* source) {
  std::string error;
  if (!options.Check(&error)) throw InvalidArgument(error);
  std::string request = options.device;
  *source = "--device";
  if (request.empty()) {
    if (const char* env = std::getenv("NESS_DEVICE"); env != nullptr && *env != '\0') {
      request = env;
      *source = "NESS_DEVICE";
    }
  }
  return Trim(request);
}

std::vector<FoundDevice> EnumerateOrThrow() {
  auto devices = EnumerateDevices();
  if (devices.empty()) {
    throw DeviceError(
        "No OpenCL device found: is an ICD installed? (Debian: apt-get install pocl-opencl-icd; "
        "scripts/install_deps.sh does it)",
        CL_DEVICE_NOT_FOUND,
        "clGetPlatformIDs");
  }
  return devices;
}

// One trimmed, non-list request against the devices present.
FoundDevice Match(const std::vector<FoundDevice>& devices,
                  const std::string& request,
                  const std::string& source) {
  if (request.empty()) {
    for (const auto& d : devices) {
      if (d.info.type == "GPU") return d;
    }
    for (const auto& d : devices) {
      if (d.info.type == "CPU" && Lower(d.info.platform_name).find("portable") != std::string::npos)
        return d;
    }
    return devices.front();
  }
  if (IsIndex(request)) {
    const long index = request.size() > 9 ? -1 : std::strtol(request.c_str(), nullptr, 10);
    if (index >= 0 && index < static_cast<long>(devices.size())) return devices[index];
    throw InvalidArgument(source + " " + request +
                          ": no device with that index; devices:" + DeviceList(devices));
  }
  const std::string needle = Lower(request);
  for (const auto& d : devices) {
    if (Lower(d.info.name).find(needle) != std::string::npos) return d;
  }
  for (const auto& d : devices) {
    if (Lower(d.info.platform_name).find(needle) != std::string::npos) return d;
  }
  throw InvalidArgument(source + " '" + request +
                        "' matches no OpenCL device; devices:" + DeviceList(devices));
}

}  // namespace

bool IsDeviceList(const std::string& request) {
  const std::string r = Lower(Trim(request));
  return r == "all" || r.find(',') != std::string::npos;
}

FoundDevice ResolveDevice(const DeviceOptions& options) {
  std::string source;
  const std::string request = RequestOf(options, &source);
  if (IsDeviceList(request)) {
    throw InvalidArgument(
        source + " '" + request +
        "' names several devices; this command runs on one (a global index "
        "or a name substring; device lists are for `ness extract` and for the ranks of "
        "`mpirun ness train`)");
  }
  return Match(EnumerateOrThrow(), request, source);
}

std::vector<FoundDevice> ResolveDevices(const DeviceOptions& options) {
  std::string source;
  const std::string request = RequestOf(options, &source);
  const auto devices = EnumerateOrThrow();
  if (Lower(request) == "all") return devices;
  if (!IsDeviceList(request)) return {Match(devices, request, source)};
  std::vector<FoundDevice> out;
  size_t begin = 0;
  while (begin <= request.size()) {
    const size_t comma = std::min(request.find(',', begin), request.size());
    const std::string entry = Trim(request.substr(begin, comma - begin));
    if (entry.empty()) {
      throw InvalidArgument(source + " '" + request +
                            "': an empty entry in the device list (give indices or name "
                            "substrings separated by commas, e.g. 0,1)");
    }
    if (Lower(entry) == "all") {
      throw InvalidArgument(source + " '" + request +
                            "': 'all' stands alone, not in a list (it names every device)");
    }
    if (out.size() >= static_cast<size_t>(kMaxDeviceListEntries)) {
      throw InvalidArgument(source + " '" + request + "': more than " +
                            std::to_string(kMaxDeviceListEntries) + " entries");
    }
    out.push_back(Match(devices, entry, source + " '" + request + "': entry"));
    begin = comma + 1;
  }
  return out;
}

}  // namespace ness::host
