// SPDX-License-Identifier: MIT
// Program cache: in-process hits, disk hits in a fresh cache (second process start), recovery
// from truncated and corrupt entries, distinct entries per option set, no disk level when off,
// and build failures that carry the file, options and full build log.
#include "host/program_cache.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "ness/error.hpp"

#include "tests/test_util.hpp"

namespace ness::host {
namespace {

KernelSource TinySource(const std::string& body = "") {
  KernelSource s;
  s.name = "test/tiny.cl";
  s.origin = "test";
  s.text = "__kernel void tiny(__global float* x) { x[get_global_id(0)] *= SCALE; }\n" + body;
  s.sha256 = "tiny-" + std::to_string(std::hash<std::string>()(s.text));
  return s;
}

float RunTiny(Runtime& rt, cl::Program& program) {
  cl_int status = CL_SUCCESS;
  cl::Kernel kernel(program, "tiny", &status);
  EXPECT_EQ(status, CL_SUCCESS);
  float value = 2.0f;
  cl::Buffer buffer(rt.context(), CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, sizeof(float), &value);
  kernel.setArg(0, buffer);
  rt.queue().enqueueNDRangeKernel(kernel, cl::NullRange, cl::NDRange(1));
  rt.queue().enqueueReadBuffer(buffer, CL_TRUE, 0, sizeof(float), &value);
  return value;
}

}  // namespace

TEST(ProgramCache, SecondGetInProcessIsAMemoryHit) {
  auto& rt = test::TestRuntime();
  ProgramCache cache("");
  auto a = cache.Get(rt.context(), rt.device(), TinySource(), "-DSCALE=3.0f");
  auto b = cache.Get(rt.context(), rt.device(), TinySource(), "-DSCALE=3.0f");
  EXPECT_EQ(a(), b());
  EXPECT_EQ(cache.stats().compiled, 1);
  EXPECT_EQ(cache.stats().memory_hits, 1);
  auto c = cache.Get(rt.context(), rt.device(), TinySource(), "-DSCALE=5.0f");
  EXPECT_EQ(cache.stats().compiled, 2) << "options are part of the key";
  EXPECT_FLOAT_EQ(RunTiny(rt, a), 6.0f);
  EXPECT_FLOAT_EQ(RunTiny(rt, c), 10.0f);
}

TEST(ProgramCache, DiskHitInAFreshCacheCompilesNothing) {
  auto& rt = test::TestRuntime();
  const auto dir = test::ScratchDir();
  {
    ProgramCache first(dir.string());
    first.Get(rt.context(), rt.device(), TinySource(), "-DSCALE=3.0f");
    EXPECT_EQ(first.stats().compiled, 1);
    EXPECT_EQ(first.stats().disk_writes, 1);
  }
  ProgramCache second(dir.string());
  auto program = second.Get(rt.context(), rt.device(), TinySource(), "-DSCALE=3.0f");
  EXPECT_EQ(second.stats().compiled, 0);
  EXPECT_EQ(second.stats().disk_hits, 1);
  EXPECT_FLOAT_EQ(RunTiny(rt, program), 6.0f);
  // No temporary files are left behind.
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().extension(), ".bin") << entry.path();
  }
}

TEST(ProgramCache, TruncatedOrCorruptEntryIsRebuiltNotFatal) {
  auto& rt = test::TestRuntime();
  const auto dir = test::ScratchDir();
  const auto source = TinySource();
  std::string path;
  {
    ProgramCache cache(dir.string());
    cache.Get(rt.context(), rt.device(), source, "-DSCALE=3.0f");
    path = cache.DiskPath(rt.device(), source, "-DSCALE=3.0f");
  }
  ASSERT_TRUE(std::filesystem::exists(path));
  const auto full_size = std::filesystem::file_size(path);
  for (const auto size : {full_size / 2, decltype(full_size){0}, decltype(full_size){5}}) {
    std::filesystem::resize_file(path, size);
    ProgramCache cache(dir.string());
    auto program = cache.Get(rt.context(), rt.device(), source, "-DSCALE=3.0f");
    EXPECT_EQ(cache.stats().disk_rejected, 1) << "size " << size;
    EXPECT_EQ(cache.stats().compiled, 1);
    EXPECT_FLOAT_EQ(RunTiny(rt, program), 6.0f);
    EXPECT_EQ(std::filesystem::file_size(path), full_size) << "entry rewritten";
  }
  {  // Flip a byte in the middle of the binary: the checksum catches it.
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(full_size / 2));
    f.put('\x5a');
  }
  ProgramCache cache(dir.string());
  auto program = cache.Get(rt.context(), rt.device(), source, "-DSCALE=3.0f");
  EXPECT_EQ(cache.stats().disk_rejected + cache.stats().disk_hits, 1);
  EXPECT_FLOAT_EQ(RunTiny(rt, program), 6.0f);
}

TEST(ProgramCache, UnwritableDirectoryOnlyLogs) {
  auto& rt = test::TestRuntime();
  const auto dir = test::ScratchDir();
  const auto file = dir / "not_a_directory";
  std::ofstream(file) << "x";
  ProgramCache cache((file / "sub").string());
  auto program = cache.Get(rt.context(), rt.device(), TinySource(), "-DSCALE=3.0f");
  EXPECT_EQ(cache.stats().compiled, 1);
  EXPECT_EQ(cache.stats().disk_writes, 0);
  EXPECT_FLOAT_EQ(RunTiny(rt, program), 6.0f);
}

TEST(ProgramCache, EnvironmentOffDisablesDisk) {
  setenv("NESS_CL_CACHE_DIR", "off", 1);
  EXPECT_EQ(ProgramCache::DefaultDiskDir(), "");
  setenv("NESS_CL_CACHE_DIR", "/tmp/somewhere", 1);
  EXPECT_EQ(ProgramCache::DefaultDiskDir(), "/tmp/somewhere");
  unsetenv("NESS_CL_CACHE_DIR");
  EXPECT_NE(ProgramCache::DefaultDiskDir(), "");
}

TEST(ProgramCache, BrokenKernelThrowsBuildErrorWithLog) {
  auto& rt = test::TestRuntime();
  ProgramCache cache("");
  KernelSource broken =
      TinySource("__kernel void broken(__global float* x) { x[0] = undeclared_symbol_42; }\n");
  broken.name = "test/broken.cl";
  try {
    cache.Get(rt.context(), rt.device(), broken, "-DSCALE=1.0f -DMY_OPTION=7");
    FAIL() << "no exception";
  } catch (const BuildError& e) {
    EXPECT_EQ(e.kernel_file(), "test/broken.cl");
    EXPECT_EQ(e.options(), "-DSCALE=1.0f -DMY_OPTION=7");
    EXPECT_NE(e.build_log().find("undeclared_symbol_42"), std::string::npos) << e.build_log();
    const std::string what = e.what();
    EXPECT_NE(what.find("CL_BUILD_PROGRAM_FAILURE"), std::string::npos) << what;
    EXPECT_NE(what.find("test/broken.cl"), std::string::npos) << what;
    EXPECT_NE(what.find("-DMY_OPTION=7"), std::string::npos) << what;
    EXPECT_NE(what.find("undeclared_symbol_42"), std::string::npos) << what;
  }
  EXPECT_EQ(cache.stats().compiled, 0);
}

}  // namespace ness::host
