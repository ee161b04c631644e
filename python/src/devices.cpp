// SPDX-License-Identifier: MIT
// The OpenCL devices (ness/device.hpp): DeviceInfo, devices(), select_device(), and the device
// keywords every class of the module takes.
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "ness/device.hpp"
#include "ness/error.hpp"

#include "python/src/bindings.hpp"

namespace ness::python {

namespace nb = nanobind;

DeviceOptions MakeDeviceOptions(const std::optional<std::string>& device,
                                const std::optional<std::string>& kernel_dir) {
  DeviceOptions options;
  if (device) options.device = *device;
  if (kernel_dir) options.kernel_dir = *kernel_dir;
  std::string error;
  if (!options.Check(&error)) throw InvalidArgument(error);
  return options;
}

void BindDevices(nb::module_& m) {
  nb::class_<DeviceInfo>(m, "DeviceInfo", "One OpenCL device (ness::DeviceInfo).")
      .def_ro("index", &DeviceInfo::index, "Global index, as `device=` and `ness --device` take.")
      .def_ro("platform_index", &DeviceInfo::platform_index)
      .def_ro("platform_name", &DeviceInfo::platform_name)
      .def_ro("platform_version", &DeviceInfo::platform_version)
      .def_ro("name", &DeviceInfo::name)
      .def_ro("vendor", &DeviceInfo::vendor)
      .def_ro("driver_version", &DeviceInfo::driver_version)
      .def_ro("type", &DeviceInfo::type, "\"GPU\", \"CPU\", \"ACCELERATOR\" or \"OTHER\".")
      .def_ro("compute_units", &DeviceInfo::compute_units)
      .def_ro("global_memory_bytes", &DeviceInfo::global_memory_bytes)
      .def_ro("max_alloc_bytes", &DeviceInfo::max_alloc_bytes)
      .def("__repr__", [](const DeviceInfo& d) { return "<ness.DeviceInfo " + Describe(d) + ">"; })
      .def("__str__", [](const DeviceInfo& d) { return Describe(d); });
  m.def("devices",
        &ListDevices,
        "Every OpenCL device of every platform ([] when no OpenCL driver is installed).");
  m.def(
      "select_device",
      [](const std::optional<std::string>& device, const std::optional<std::string>& kernel_dir) {
        return SelectDevice(MakeDeviceOptions(device, kernel_dir));
      },
      nb::arg("device") = nb::none(),
      nb::arg("kernel_dir") = nb::none(),
      "The device a class given `device` would use: an index (\"0\") or a case-insensitive "
      "substring of the device or platform name; None: $NESS_DEVICE, else the first GPU, else "
      "the PoCL CPU device. Raises ValueError, listing the devices, when nothing matches.");
}

}  // namespace ness::python
