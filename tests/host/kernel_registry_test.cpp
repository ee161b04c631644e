// SPDX-License-Identifier: MIT
// Embedded kernel sources: hashes match the text, the source tree copy matches the embedded
// copy, includes resolve, and missing files give IoError naming the file.
#include "host/kernel_registry.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "ness/error.hpp"

#include "host/util/sha256.hpp"
#include "tests/test_util.hpp"

namespace ness::host {

TEST(KernelRegistry, EmbedsEveryProgramWithItsSha256) {
  const auto programs = ListKernelPrograms();
  ASSERT_FALSE(programs.empty());
  EXPECT_NE(std::find(programs.begin(), programs.end(), "common/selfcheck.cl"), programs.end());
  for (int i = 0; i < kNumEmbeddedKernelFiles; ++i) {
    const auto& f = kEmbeddedKernelFiles[i];
    EXPECT_EQ(Sha256Hex(std::string(f.text, f.length)), f.sha256) << f.name;
  }
}

TEST(KernelRegistry, DiskCopyMatchesEmbeddedCopy) {
  const std::string dir = test::SourceDir() + "/kernels";
  for (const auto& name : ListKernelPrograms()) {
    const auto embedded = LoadKernelSource(name, "");
    const auto disk = LoadKernelSource(name, dir);
    EXPECT_EQ(embedded.sha256, disk.sha256) << name << ": rebuild to re-embed";
    EXPECT_EQ(disk.origin, dir);
  }
}

TEST(KernelRegistry, ResolvesIncludesOnceEach) {
  const auto dir = test::ScratchDir();
  std::filesystem::create_directories(dir / "a");
  std::ofstream(dir / "a/common.clh") << "#define ONE 1\n";
  std::ofstream(dir / "a/main.cl")
      << "#include \"a/common.clh\"\n#include \"a/common.clh\"\nint x = ONE;\n";
  const auto source = LoadKernelSource("a/main.cl", dir.string());
  EXPECT_EQ(source.text, std::string(kProgramPrelude) + "#define ONE 1\nint x = ONE;\n");
  EXPECT_EQ(source.sha256, Sha256Hex(source.text));
}

TEST(KernelRegistry, MissingFileNamesIt) {
  try {
    LoadKernelSource("nope/missing.cl", "");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("nope/missing.cl"), std::string::npos);
  }
  EXPECT_THROW(LoadKernelSource("nope/missing.cl", "/nonexistent"), IoError);
}

}  // namespace ness::host
