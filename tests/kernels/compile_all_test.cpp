// SPDX-License-Identifier: MIT
// Every kernels/*.cl program builds on the test device with its default options.
#include <gtest/gtest.h>

#include "ness/error.hpp"

#include "host/kernel_registry.hpp"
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
