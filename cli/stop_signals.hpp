// SPDX-License-Identifier: MIT
// SIGINT and SIGTERM during a long command (`ness extract`, `ness match`; docs/reliability.md):
// while a StopSignals lives, the first signal sets the cancel flag the library polls (the
// command then stops after the current item, keeping what is finished) and a second one ends
// the process at once; the default handlers are back when it goes out of scope.
#pragma once

#include <atomic>
#include <string>

namespace ness::cli {

class StopSignals {
 public:
  StopSignals();  // clears the flag and installs the handler
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  // The flag for the library's cancel callback (true once a signal came).
  const std::atomic<bool>* cancel() const;

  // The exit of an interrupted run: CommandExit "interrupted by SIGINT with <left> <items> left;
  // the output holds the finished ones: rerun with --resume", exit status 128 + the signal.
  [[noreturn]] static void ThrowInterrupted(long long left, const std::string& items);
};

}  // namespace ness::cli
