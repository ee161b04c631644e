// SPDX-License-Identifier: MIT
// `ness tune`: searches the conv kernels' tile sizes for the selected device and stores the
// winners next to the program cache (ness/tune.hpp).
#include <cstdio>
#include <memory>
#include <string>

#include "ness/error.hpp"
#include "ness/tune.hpp"

#include "cli/commands.hpp"
#include "cli/progress.hpp"

namespace ness::cli {

void RegisterTuneCommand(CLI::App& app) {
  auto options = std::make_shared<TuneOptions>();
  auto no_save = std::make_shared<bool>(false);
  auto quiet = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand(
      "tune",
      "Search the U-Net conv kernels' tile sizes for this device; store the winners next to "
      "the program cache (read by the engine)");
  AddDeviceOptions(cmd, &options->device);
  cmd->add_option("--profile", options->profile, "Kernel profile: cpu or gpu (default: by device)");
  cmd->add_option("--width", options->width, "Width of the full-resolution layer timed")
      ->capture_default_str();
  cmd->add_option("--height", options->height, "Height of the full-resolution layer timed")
      ->capture_default_str();
  cmd->add_option("--repeats", options->repeats, "Timed runs per candidate (best is kept)")
      ->capture_default_str();
  cmd->add_option("--cache-dir", options->cache_dir, "Directory of the tuned-tiles file");
  cmd->add_flag("--no-save", *no_save, "Only report, do not store the winners");
  cmd->add_flag("--quiet", *quiet, "Do not print one line per candidate");
  cmd->callback([options, no_save, quiet] {
    options->save = !*no_save;
    const TuneReport report = RunTune(*options, StderrProgress(*quiet));
    std::printf("%s", report.Summary().c_str());
  });
}

}  // namespace ness::cli
