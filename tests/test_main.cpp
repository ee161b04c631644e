// SPDX-License-Identifier: MIT
// GoogleTest main for every ness test: prints the OpenCL device that device tests will use
// (selected as the library does: $NESS_DEVICE or the default rule) and gives each test a
// reproducible seed (TestSeed()), printed on failure; removes the ScratchDir() of every passed
// test.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include "ness/device.hpp"
#include "ness/error.hpp"

#include "tests/test_util.hpp"

namespace {

// The seed is taken at test start: OnTestPartResult runs under GoogleTest's UnitTest mutex,
// so calling current_test_info() (TestSeed()) there would deadlock on the first failure.
class SeedPrinter : public ::testing::EmptyTestEventListener {
  void OnTestStart(const ::testing::TestInfo&) override { seed_ = ness::test::TestSeed(); }
  void OnTestPartResult(const ::testing::TestPartResult& result) override {
    if (result.failed()) std::fprintf(stderr, "  (test seed %u)\n", seed_);
  }
  unsigned seed_ = 0;
};

class ScratchCleaner : public ::testing::EmptyTestEventListener {
  void OnTestEnd(const ::testing::TestInfo& info) override {
    if (info.result() == nullptr || info.result()->Failed()) return;
    std::error_code ec;
    std::filesystem::remove_all(ness::test::ScratchDirPath(info), ec);
  }
};

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::UnitTest::GetInstance()->listeners().Append(new SeedPrinter);
  ::testing::UnitTest::GetInstance()->listeners().Append(new ScratchCleaner);
  try {
    const auto device = ness::SelectDevice(ness::DeviceOptions{});
    std::printf("[ ness     ] device %s\n", ness::Describe(device).c_str());
  } catch (const ness::Error& e) {
    std::printf("[ ness     ] no device selected: %s\n", e.what());
  }
  return RUN_ALL_TESTS();
}
