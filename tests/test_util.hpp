// SPDX-License-Identifier: MIT
// Shared test helpers: a per-test seed derived from the test's full name (so every test is
// reproducible and independent of order), random fills, a scratch directory, file and error
// helpers, blurred noise images, and the shared Runtime for device tests.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "ness/error.hpp"

#include "host/runtime.hpp"

namespace ness::test {

// The one finite-difference gradient of the tests: the central difference
// (f(point + h e_i) - f(point - h e_i)) / 2h, f mapping a whole vector to the scalar loss.
template <typename F>
double CentralDifference(F&& f, const std::vector<double>& point, size_t i, double h) {
  auto plus = point, minus = point;
  plus[i] += h;
  minus[i] -= h;
  return (f(plus) - f(minus)) / (2 * h);
}

// |fd - analytic| relative to the larger of the two and `floor` (gradients that are exactly 0,
// such as biases feeding a BatchNorm, give finite differences of pure rounding noise).
inline double RelativeGradientError(double fd, double analytic, double floor = 1e-4) {
  return std::abs(fd - analytic) / std::max({std::abs(fd), std::abs(analytic), floor});
}

// FNV-1a of "Suite.Name", stable across runs and platforms.
inline uint32_t TestSeed() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "none";
  uint32_t h = 2166136261u;
  for (unsigned char c : name) h = (h ^ c) * 16777619u;
  return h;
}

inline std::mt19937 TestRng() { return std::mt19937(TestSeed()); }

inline std::vector<float> RandomFloats(size_t n,
                                       std::mt19937& rng,
                                       float lo = -1.f,
                                       float hi = 1.f) {
  std::uniform_real_distribution<float> dist(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = dist(rng);
  return v;
}

// The scratch directory of the running test (not created).
inline std::filesystem::path ScratchDirPath(const ::testing::TestInfo& info) {
  return std::filesystem::temp_directory_path() /
         ("ness_test_" + std::string(info.test_suite_name()) + "_" + info.name() + "_" +
          std::to_string(::getpid()));
}

// A fresh empty directory under the system temp dir, unique per test. tests/test_main.cpp
// removes it when the test passes and keeps it (for inspection) when it fails.
inline std::filesystem::path ScratchDir() {
  const auto dir = ScratchDirPath(*::testing::UnitTest::GetInstance()->current_test_info());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// rows x cols uniform noise in [0, hi) (CV_32FC1, drawn row by row from `rng`), blurred with a
// Gaussian of `sigma` px.
inline cv::Mat BlurredUniformNoise(int rows, int cols, float hi, double sigma, std::mt19937& rng) {
  cv::Mat noise(rows, cols, CV_32FC1), out;
  std::uniform_real_distribution<float> u(0.f, hi);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) noise.at<float>(r, c) = u(rng);
  cv::GaussianBlur(noise, out, cv::Size(0, 0), sigma);
  return out;
}

// Writes `bytes` to `path` (binary), creating its parent folders.
inline void WriteFile(const std::filesystem::path& path, const std::string& bytes) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out << bytes;
  EXPECT_TRUE(out.good()) << path;
}

// The bytes of the file at `path` ("" when it cannot be read).
inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// The message of the `E` that `fn` throws; `none` when it throws nothing.
template <typename E = Error>
std::string ErrorOf(const std::function<void()>& fn, const std::string& none = "(no error)") {
  try {
    fn();
  } catch (const E& e) {
    return e.what();
  }
  return none;
}

// Expects `fn` to throw IoError with a message holding every one of `parts`.
inline void ExpectIoErrorWith(const std::function<void()>& fn,
                              const std::vector<std::string>& parts) {
  try {
    fn();
    ADD_FAILURE() << "no IoError thrown";
  } catch (const IoError& e) {
    for (const auto& p : parts)
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what() << " lacks " << p;
  }
}

// Expects options.Check to fail with an error naming `field`.
template <typename Options>
void ExpectCheckFails(const Options& options, const std::string& field) {
  std::string error;
  EXPECT_FALSE(options.Check(&error)) << field;
  EXPECT_NE(error.find(field), std::string::npos) << error;
}

// Expects options.Check to refuse `negative`, NaN and infinity in the float `member`, named
// `field` in the error.
template <typename Options>
void ExpectRejectsNegativeAndNonFinite(Options options,
                                       float Options::*member,
                                       const std::string& field,
                                       float negative) {
  for (float bad : {negative,
                    std::numeric_limits<float>::quiet_NaN(),
                    std::numeric_limits<float>::infinity()}) {
    options.*member = bad;
    ExpectCheckFails(options, field);
  }
}

// The device tests run on (default selection or $NESS_DEVICE), with the disk cache off so that
// tests never depend on earlier runs. Shared by every test of one executable.
inline host::Runtime& TestRuntime() {
  static std::shared_ptr<host::Runtime> runtime = host::Runtime::Create(DeviceOptions{}, "");
  return *runtime;
}

// The source tree (set by CTest), for test data.
inline std::string SourceDir() {
  const char* dir = std::getenv("NESS_SOURCE_DIR");
  return dir ? dir : ".";
}

}  // namespace ness::test
