// SPDX-License-Identifier: MIT
// The process-wide warning handler of ness/progress.hpp.
#include "ness/progress.hpp"

#include <mutex>
#include <utility>

namespace ness {
namespace {

std::mutex& HandlerMutex() {
  static std::mutex m;
  return m;
}

ProgressCallback& Handler() {
  static ProgressCallback h;
  return h;
}

}  // namespace

void SetWarningHandler(ProgressCallback handler) {
  std::lock_guard<std::mutex> lock(HandlerMutex());
  Handler() = std::move(handler);
}

void Warn(const std::string& line) noexcept {
  try {
    std::lock_guard<std::mutex> lock(HandlerMutex());
    if (Handler()) Handler()(line);
  } catch (...) {  // a warning never turns into a failure
  }
}

}  // namespace ness
