// SPDX-License-Identifier: MIT
// Shared test helpers: a per-test seed derived from the test's full name (so every test is
// reproducible and independent of order), random fills, a scratch directory, and the shared
// Runtime for device tests.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "host/runtime.hpp"

namespace ness::test {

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
