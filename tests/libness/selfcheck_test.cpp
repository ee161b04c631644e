// SPDX-License-Identifier: MIT
// The self-check builds every program and its kernel matches the host; with a disk cache the
// second run compiles nothing.
#include "ness/selfcheck.hpp"

#include <gtest/gtest.h>

#include <cstdlib>

#include "host/kernel_registry.hpp"
#include "tests/test_util.hpp"

namespace ness {

TEST(SelfCheck, SecondStartCompilesNothing) {
  const auto dir = test::ScratchDir();
  setenv("NESS_CL_CACHE_DIR", dir.c_str(), 1);
  const auto first = RunSelfCheck(DeviceOptions{});
  const auto second = RunSelfCheck(DeviceOptions{});
  unsetenv("NESS_CL_CACHE_DIR");
  const int programs = static_cast<int>(host::ListKernelPrograms().size());
  EXPECT_TRUE(first.passed) << first.Summary();
  EXPECT_EQ(first.compiled, programs);
  EXPECT_EQ(second.compiled, 0) << second.Summary();
  EXPECT_EQ(second.disk_hits, programs);
  EXPECT_TRUE(second.passed);
  EXPECT_LT(first.max_abs_error, 1e-6);
}

}  // namespace ness
