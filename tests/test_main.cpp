// SPDX-License-Identifier: MIT
// GoogleTest main for every ness test: prints the OpenCL device that device tests will use
// (selected as the library does: $NESS_DEVICE or the default rule) and gives each test a
// reproducible seed (TestSeed()), printed on failure; removes the ScratchDir() of every passed
// test.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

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
  int status = RUN_ALL_TESTS();
#if defined(__SANITIZE_ADDRESS__)
  // LeakSanitizer's exit-time scan can race with the PoCL worker threads being torn down
  // ("Tracer caught signal 11 ... LeakSanitizer has encountered a fatal error"). Scan now,
  // while those threads are idle, and leave without the exit-time scan.
  if (__lsan_do_recoverable_leak_check() != 0) status = 1;
  std::fflush(nullptr);
  std::_Exit(status);
#endif
  return status;
}
