// SPDX-License-Identifier: MIT
// StopSignals (see stop_signals.hpp): one process-wide flag and signal number, set by a C handler.
#include "cli/stop_signals.hpp"

#include <csignal>

#include "cli/commands.hpp"

namespace ness::cli {
namespace {

std::atomic<bool> g_cancel{false};
std::atomic<int> g_signal{0};

extern "C" void OnStopSignal(int signal) {
  g_signal.store(signal);
  g_cancel.store(true);
  std::signal(SIGINT, SIG_DFL);  // a second Ctrl-C ends the process at once
  std::signal(SIGTERM, SIG_DFL);
}

}  // namespace

StopSignals::StopSignals() {
  g_cancel = false;
  g_signal = 0;
  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
}

StopSignals::~StopSignals() {
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}

const std::atomic<bool>* StopSignals::cancel() const { return &g_cancel; }

void StopSignals::ThrowInterrupted(long long left, const std::string& items) {
  const int signal = g_signal.load() != 0 ? g_signal.load() : SIGINT;
  throw CommandExit(std::string("interrupted by ") + (signal == SIGTERM ? "SIGTERM" : "SIGINT") +
                        " with " + std::to_string(left) + " " + items +
                        " left; the output holds the finished ones: rerun with --resume",
                    128 + signal);
}

}  // namespace ness::cli
