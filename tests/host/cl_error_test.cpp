// SPDX-License-Identifier: MIT
// OpenCL status names and the DeviceError message format.
#include "host/cl/cl_error.hpp"

#include <gtest/gtest.h>

#include "ness/error.hpp"

namespace ness::host {

TEST(ClError, NamesCodes) {
  EXPECT_STREQ(ClErrorName(CL_SUCCESS), "CL_SUCCESS");
  EXPECT_STREQ(ClErrorName(-54), "CL_INVALID_WORK_GROUP_SIZE");
  EXPECT_STREQ(ClErrorName(-11), "CL_BUILD_PROGRAM_FAILURE");
  EXPECT_STREQ(ClErrorName(-1001), "CL_PLATFORM_NOT_FOUND_KHR");
  EXPECT_STREQ(ClErrorName(-12345), "CL_UNKNOWN_ERROR");
}

TEST(ClError, CheckThrowsDeviceErrorWithNameCallAndKernel) {
  EXPECT_NO_THROW(NESS_CL_CHECK(CL_SUCCESS, "clFinish", ""));
  try {
    NESS_CL_CHECK(-54, "clEnqueueNDRangeKernel", "conv2d_fwd");
    FAIL() << "no exception";
  } catch (const DeviceError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("OpenCL error CL_INVALID_WORK_GROUP_SIZE (-54) in clEnqueueNDRangeKernel "
                        "[conv2d_fwd] at "),
              std::string::npos)
        << what;
    EXPECT_EQ(e.status(), -54);
    EXPECT_EQ(e.call(), "clEnqueueNDRangeKernel");
  }
}

TEST(ClError, DeviceErrorIsANessError) { EXPECT_THROW(NESS_CL_CHECK(-5, "clFinish", ""), Error); }

}  // namespace ness::host
