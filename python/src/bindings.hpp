// SPDX-License-Identifier: MIT
// The parts of the extension module ness._ness, one function per file (docs/python.md).
#pragma once

#include <nanobind/nanobind.h>

#include <optional>
#include <string>

#include "ness/device_info.hpp"

namespace ness::python {

void BindErrors(nanobind::module_& m);       // errors.cpp: ness::Error -> Python exceptions
void BindDevices(nanobind::module_& m);      // devices.cpp: DeviceInfo, devices(), select_device()
void BindDetector(nanobind::module_& m);     // detector.cpp: Detector, Detection
void BindDescriptors(nanobind::module_& m);  // descriptors.cpp: describe()
void BindStability(nanobind::module_& m);    // stability.cpp: StabilityScorer
void BindNessModel(nanobind::module_& m);    // ness_model.cpp: NessModel, the default model

// DeviceOptions from the keywords every class takes (device=None, kernel_dir=None).
DeviceOptions MakeDeviceOptions(const std::optional<std::string>& device,
                                const std::optional<std::string>& kernel_dir);

// The NeSS-ST model when none is given: $NESS_MODEL, else the package's copy (set at import by
// ness/__init__.py), else ness::DefaultModelPath(). Throws IoError when none exists.
std::string ResolveModelPath(const std::optional<std::string>& model);

}  // namespace ness::python
