// SPDX-License-Identifier: MIT
// The subcommands of `ness`. Each Register* adds one CLI11 subcommand whose callback does the
// work and throws ness::Error on failure; main() turns that into a message and exit code 1.
#pragma once

#include <CLI/CLI.hpp>

#include "ness/device.hpp"

namespace ness::cli {

// Adds --device and --kernel-dir to a subcommand, filling `options`.
void AddDeviceOptions(CLI::App* command, DeviceOptions* options);

void RegisterDevicesCommand(CLI::App& app);
void RegisterSelfCheckCommand(CLI::App& app);
void RegisterTrainCommand(CLI::App& app);

}  // namespace ness::cli
