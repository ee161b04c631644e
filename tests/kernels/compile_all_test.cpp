// SPDX-License-Identifier: MIT
// Every kernels/*.cl program builds on the test device with its default options, and the
// compiler has nothing to say about it (no warning in the build log; a build that warns prints
// "N warnings generated." on PoCL's stderr at a user's first run).
#include <gtest/gtest.h>

#include "ness/error.hpp"

#include "host/kernel_registry.hpp"
#include "host/program_cache.hpp"
#include "tests/test_util.hpp"

namespace ness {

class CompileAll : public ::testing::TestWithParam<std::string> {};

TEST_P(CompileAll, BuildsWithDefaultOptions) {
  auto& rt = test::TestRuntime();
  try {
    cl::Program program = rt.GetProgram(GetParam());
    std::vector<cl::Kernel> kernels;
    EXPECT_EQ(program.createKernels(&kernels), CL_SUCCESS);
    EXPECT_FALSE(kernels.empty()) << GetParam() << " defines no kernel";
  } catch (const BuildError& e) {
    FAIL() << e.what();
  }
}

TEST_P(CompileAll, BuildsWithoutCompilerOutput) {
  auto& rt = test::TestRuntime();
  host::KernelSource source = host::LoadKernelSource(GetParam(), "");
  // A comment of this run makes the text new to PoCL's own binary cache: a cached build has no
  // log to check.
  source.text += "\n// build-log check " + std::to_string(test::TestSeed()) + " " +
                 std::to_string(::getpid()) + "\n";
  const cl::Program program = host::BuildFromSource(rt.context(), rt.device(), source, "");
  const std::string log = host::ProgramBuildLog(program, rt.device());
  EXPECT_EQ(log.find("warning"), std::string::npos) << GetParam() << ":\n" << log.substr(0, 4000);
  EXPECT_EQ(log.find("error"), std::string::npos) << GetParam() << ":\n" << log.substr(0, 4000);
}

INSTANTIATE_TEST_SUITE_P(Kernels,
                         CompileAll,
                         ::testing::ValuesIn(host::ListKernelPrograms()),
                         [](const auto& info) {
                           std::string name = info.param;
                           for (auto& c : name) {
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           }
                           return name;
                         });

}  // namespace ness
