// SPDX-License-Identifier: MIT
// io::CheckReadInChild (libness/src/io/contained_read): a read that returns or throws passes
// (the caller's own read reports a throw); a read that dies by a signal or outlives its time is
// an IoError naming the file; the calling process survives either way. With a file on which
// libhdf5 1.10 crashes (tests/extract/data/libhdf5_crash.h5, found by the hdf5 fuzz target, a
// segmentation fault in H5F__accum_read under H5G__stab_lookup): the IMC-PT calibration reader
// reports it.
#include "libness/src/io/contained_read.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include "ness/error.hpp"

#include "libness/src/eval/pose/calibration_io.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

using ::testing::HasSubstr;

std::string MessageOf(const std::function<void()>& read, double timeout = 60) {
  try {
    io::CheckReadInChild("/data/damaged.h5", "--resume", read, timeout);
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}

TEST(CheckReadInChild, AReadThatReturnsPasses) {
  EXPECT_EQ(MessageOf([] {}), "");
}

TEST(CheckReadInChild, AReadThatThrowsIsLeftToTheCaller) {
  EXPECT_EQ(MessageOf([] { throw IoError("bad"); }), "");
  EXPECT_EQ(MessageOf([] { throw std::runtime_error("other"); }), "");
}

TEST(CheckReadInChild, ACrashIsAnErrorNamingTheFile) {
  for (int sig : {SIGSEGV, SIGABRT, SIGBUS}) {
    const std::string m = MessageOf([sig] { raise(sig); });
    EXPECT_THAT(m, HasSubstr("/data/damaged.h5: --resume: damaged file: the reader crashed"));
    EXPECT_THAT(m, HasSubstr("signal " + std::to_string(sig)));
  }
}

TEST(CheckReadInChild, AHangIsStoppedAfterTheTimeout) {
  const auto start = std::chrono::steady_clock::now();
  const std::string m =
      MessageOf([] { std::this_thread::sleep_for(std::chrono::seconds(30)); }, 0.3);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_THAT(m, HasSubstr("/data/damaged.h5: --resume: reading it took longer than"));
  EXPECT_LT(s, 10.0);  // stopped, not waited for
}

TEST(CheckReadInChild, TheChildsWritesDoNotReachTheParent) {
  int value = 1;
  EXPECT_EQ(MessageOf([&value] { value = 2; }), "");
  EXPECT_EQ(value, 1);
}

// A copy of the crashing file in the test's scratch folder.
std::filesystem::path CrashingFile(const std::string& name) {
  const std::filesystem::path path = test::ScratchDir() / name;
  std::filesystem::copy_file(test::SourceDir() + "/tests/extract/data/libhdf5_crash.h5",
                             path,
                             std::filesystem::copy_options::overwrite_existing);
  return path;
}

TEST(LibHdf5Crash, ImcPtCalibrationReportsTheFile) {
  const auto path = CrashingFile("calibration_00.h5");
  try {
    pose_internal::ReadImcPtCalibration(path.string());
    FAIL() << "reading a calibration file libhdf5 crashes on succeeded";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path.string() + ": IMC-PT calibration: damaged file"));
  }
}

}  // namespace
}  // namespace ness
