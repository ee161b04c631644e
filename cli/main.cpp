// SPDX-License-Identifier: MIT
// Entry point of the `ness` command: dispatches to subcommands, prints ness::Error messages to
// stderr and returns 1 on failure, 0 on success (an interrupted command: 128 + the signal).
// Running out of memory is reported the same way (std::bad_alloc), never through
// std::terminate.
#include <cstdio>
#include <exception>
#include <new>

#include "ness/error.hpp"
#include "ness/version.hpp"

#include "cli/commands.hpp"
#include "cli/progress.hpp"

int main(int argc, char** argv) {
  ness::SetWarningHandler(ness::cli::StderrProgress(false, "ness: "));
  CLI::App app{"ness: NeSS-ST keypoints on OpenCL (PoCL on CPUs, GPU drivers in production)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "ness " NESS_VERSION);
  ness::cli::RegisterDevicesCommand(app);
  ness::cli::RegisterSelfCheckCommand(app);
  ness::cli::RegisterExtractCommand(app);
  ness::cli::RegisterMatchCommand(app);
  ness::cli::RegisterMergeCommand(app);
  ness::cli::RegisterTrainCommand(app);
  ness::cli::RegisterEvalHomographyCommand(app);
  ness::cli::RegisterMakeBenchmarkHomographyCommand(app);
  ness::cli::RegisterReportCommand(app);
  ness::cli::RegisterEvalPoseCommand(app);
  ness::cli::RegisterMakeBenchmarkPoseCommand(app);
  ness::cli::RegisterEvalSfmCommand(app);
  ness::cli::RegisterMakeBenchmarkSfmCommand(app);
  ness::cli::RegisterEvalModelCommand(app);
  ness::cli::RegisterTuneCommand(app);
  ness::cli::RegisterMakeListsCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const ness::cli::CommandExit& e) {
    std::fprintf(stderr, "ness: %s\n", e.what());
    return e.status();
  } catch (const ness::Error& e) {
    std::fprintf(stderr, "ness: error: %s\n", e.what());
    return 1;
  } catch (const std::bad_alloc& e) {
    std::fprintf(stderr,
                 "ness: error: out of memory (%s): the options ask for more memory than this "
                 "system grants; use smaller sizes (crop, batch, image, threads)\n",
                 e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ness: unexpected error: %s\n", e.what());
    return 1;
  }
  return 0;
}
