// SPDX-License-Identifier: MIT
// `ness devices` (list OpenCL devices, marking the selected ones) and `ness selfcheck` (build
// every kernel program and run a kernel check on the selected device).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "ness/device.hpp"
#include "ness/error.hpp"
#include "ness/selfcheck.hpp"

#include "cli/commands.hpp"

namespace ness::cli {

void AddDeviceOptions(CLI::App* command, DeviceOptions* options) {
  command->add_option("--device",
                      options->device,
                      "OpenCL device: global index or case-insensitive name substring "
                      "(default: $NESS_DEVICE, else the first GPU, else the PoCL CPU device); "
                      "extract and devices also take 'all' or a list '0,1'");
  command->add_option("--kernel-dir",
                      options->kernel_dir,
                      "load kernels/*.cl from this directory instead of the embedded copies "
                      "(default: $NESS_KERNEL_DIR)");
}

void RegisterDevicesCommand(CLI::App& app) {
  auto options = std::make_shared<DeviceOptions>();  // owned by the callback
  CLI::App* command = app.add_subcommand("devices", "List OpenCL platforms and devices");
  AddDeviceOptions(command, options.get());
  command->callback([options] {
    const auto devices = ListDevices();
    if (devices.empty()) {
      throw DeviceError(
          "no OpenCL platform found (install pocl-opencl-icd: scripts/install_deps.sh)",
          -1001,
          "clGetPlatformIDs");
    }
    // A device list (`all`, `0,1`) marks each of its devices; a device named twice is listed
    // once here, `selected:` names every entry (docs/extraction.md section Several devices).
    const std::vector<DeviceInfo> selected = SelectDevices(*options);
    for (const auto& d : devices) {
      bool chosen = false;
      for (const auto& s : selected) chosen |= s.index == d.index;
      std::printf("%s %s\n", chosen ? "*" : " ", Describe(d).c_str());
    }
    std::string names;
    for (const auto& s : selected) {
      names += (names.empty() ? "#" : ", #") + std::to_string(s.index) + " " + s.name;
    }
    std::printf("selected: %s\n", names.c_str());
  });
}

void RegisterSelfCheckCommand(CLI::App& app) {
  auto options = std::make_shared<DeviceOptions>();
  CLI::App* command = app.add_subcommand(
      "selfcheck", "Build every kernel program on the selected device and check one kernel");
  AddDeviceOptions(command, options.get());
  command->callback([options] {
    const SelfCheckReport report = RunSelfCheck(*options);
    std::printf("%s", report.Summary().c_str());
    if (!report.passed) throw Error("self-check failed on " + report.device.name);
  });
}

}  // namespace ness::cli
