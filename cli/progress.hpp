// SPDX-License-Identifier: MIT
// Progress of `ness extract` and `ness match` on stderr: a redrawn bar (done/total, items/s,
// ETA) when stderr is a terminal, plain lines every few seconds otherwise. Error lines are
// printed between.
#pragma once

#include <chrono>
#include <string>

#include "ness/progress.hpp"

namespace ness::cli {

// The printer of the libraries' progress lines (ness/progress.hpp): "<prefix><line>" on stderr;
// empty when quiet.
ProgressCallback StderrProgress(bool quiet, const std::string& prefix = "");

class ProgressReporter {
 public:
  enum class Mode { kAuto, kBar, kLines, kNone };
  // `unit` names what is counted ("images", "pairs"); `command` starts the plain lines.
  ProgressReporter(Mode mode,
                   int total,
                   double line_interval_s = 5.0,
                   std::string unit = "images",
                   std::string command = "ness extract");

  // After each image: redraws the bar (at most 10 times a second) or prints a line when
  // line_interval_s passed since the last one.
  void Update(int done, int failed, double seconds);
  // One message on its own line (the bar is cleared first and redrawn at the next Update).
  void Message(const std::string& line);
  // Final state (bar completed and newline; or a last line).
  void Finish(int done, int failed, double seconds);

  static Mode ParseMode(const std::string& name);  // auto, bar, lines, none

 private:
  std::string Text(int done, int failed, double seconds, bool bar) const;

  Mode mode_;
  int total_;
  double interval_;
  std::string unit_;
  std::string command_;
  double last_print_ = -1e9;
  bool bar_drawn_ = false;
};

}  // namespace ness::cli
