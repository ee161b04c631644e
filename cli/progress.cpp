// SPDX-License-Identifier: MIT
// Terminal progress bar / periodic progress lines for `ness extract` and `ness match`.
#include "cli/progress.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <utility>

#include "ness/error.hpp"

namespace ness::cli {

ProgressCallback StderrProgress(bool quiet, const std::string& prefix) {
  if (quiet) return {};
  return [prefix](const std::string& line) {
    std::fprintf(stderr, "%s%s\n", prefix.c_str(), line.c_str());
  };
}

namespace {

std::string Clock(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const long s = std::lround(seconds);
  char buf[32];
  if (s >= 3600) {
    std::snprintf(buf, sizeof(buf), "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  } else {
    std::snprintf(buf, sizeof(buf), "%02ld:%02ld", s / 60, s % 60);
  }
  return buf;
}

}  // namespace

ProgressReporter::Mode ProgressReporter::ParseMode(const std::string& name) {
  if (name == "auto") return Mode::kAuto;
  if (name == "bar") return Mode::kBar;
  if (name == "lines") return Mode::kLines;
  if (name == "none") return Mode::kNone;
  throw InvalidArgument("unknown progress mode '" + name + "' (valid: auto, bar, lines, none)");
}

ProgressReporter::ProgressReporter(
    Mode mode, int total, double line_interval_s, std::string unit, std::string command)
    : mode_(mode),
      total_(total),
      interval_(line_interval_s),
      unit_(std::move(unit)),
      command_(std::move(command)) {
  if (mode_ == Mode::kAuto) mode_ = ::isatty(STDERR_FILENO) ? Mode::kBar : Mode::kLines;
}

std::string ProgressReporter::Text(int done, int failed, double seconds, bool bar) const {
  const double rate = seconds > 0 ? done / seconds : 0;
  const double eta = rate > 0 ? (total_ - done) / rate : NAN;
  char buf[160];
  std::string head;
  if (bar) {
    constexpr int kWidth = 28;
    const int filled = total_ > 0 ? done * kWidth / total_ : kWidth;
    head = "[" + std::string(static_cast<size_t>(filled), '#') +
           std::string(static_cast<size_t>(kWidth - filled), '.') + "] ";
  } else {
    head = command_ + ": ";
  }
  std::snprintf(buf,
                sizeof(buf),
                "%d/%d %s%s, %.2f %s/s, elapsed %s, ETA %s",
                done,
                total_,
                unit_.c_str(),
                failed ? (", " + std::to_string(failed) + " failed").c_str() : "",
                rate,
                unit_.c_str(),
                Clock(seconds).c_str(),
                Clock(eta).c_str());
  return head + buf;
}

void ProgressReporter::Update(int done, int failed, double seconds) {
  if (mode_ == Mode::kBar) {
    if (seconds - last_print_ < 0.1 || done >= total_) return;  // Finish draws the last
    std::fprintf(stderr, "\r%s\033[K", Text(done, failed, seconds, true).c_str());
    std::fflush(stderr);
    bar_drawn_ = true;
  } else if (mode_ == Mode::kLines) {
    if (seconds - last_print_ < interval_ || done >= total_) return;  // Finish prints the last
    std::fprintf(stderr, "%s\n", Text(done, failed, seconds, false).c_str());
  } else {
    return;
  }
  last_print_ = seconds;
}

void ProgressReporter::Message(const std::string& line) {
  if (mode_ == Mode::kBar && bar_drawn_) std::fprintf(stderr, "\r\033[K");
  std::fprintf(stderr, "%s\n", line.c_str());
  if (mode_ == Mode::kBar) {
    bar_drawn_ = false;
    last_print_ = -1e9;  // redraw the bar at the next update
  }
}

void ProgressReporter::Finish(int done, int failed, double seconds) {
  if (mode_ == Mode::kBar) {
    std::fprintf(stderr, "\r%s\033[K\n", Text(done, failed, seconds, true).c_str());
  } else if (mode_ == Mode::kLines) {
    std::fprintf(stderr, "%s\n", Text(done, failed, seconds, false).c_str());
  }
  std::fflush(stderr);
}

}  // namespace ness::cli
