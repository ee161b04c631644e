// SPDX-License-Identifier: MIT
// The warning handler of ness/progress.hpp and util::Format.
#include "ness/progress.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "base/util/format.hpp"

namespace ness {
namespace {

TEST(Progress, WarningsGoToTheHandlerOrNowhere) {
  Warn("dropped: no handler yet");
  std::vector<std::string> lines;
  SetWarningHandler([&](const std::string& line) { lines.push_back(line); });
  Warn("first");
  Warn(util::Format("second %d %s", 2, "x"));
  SetWarningHandler([](const std::string&) { throw std::runtime_error("handler failed"); });
  EXPECT_NO_THROW(Warn("never thrown"));
  SetWarningHandler(nullptr);
  Warn("dropped again");
  EXPECT_EQ(lines, (std::vector<std::string>{"first", "second 2 x"}));
}

TEST(Progress, FormatHandlesLongAndEmptyText) {
  EXPECT_EQ(util::Format("%s", ""), "");
  const std::string big(5000, 'a');
  EXPECT_EQ(util::Format("<%s>", big.c_str()), "<" + big + ">");
}

}  // namespace
}  // namespace ness
