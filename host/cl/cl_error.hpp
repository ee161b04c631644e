// SPDX-License-Identifier: MIT
// OpenCL status codes to names, and the checks that turn a failed call into ness::DeviceError
// with a message of the form
//   OpenCL error CL_INVALID_WORK_GROUP_SIZE (-54) in clEnqueueNDRangeKernel [kernel] at file:line
#pragma once

#include <string>

#include "host/cl/opencl.hpp"

namespace ness::host {

// "CL_INVALID_VALUE" for -30; "CL_UNKNOWN_ERROR" for codes not in the table.
const char* ClErrorName(cl_int status);

// The full message for a failed call; `what` (kernel or buffer name) may be empty.
std::string ClErrorMessage(
    cl_int status, const char* call, const std::string& what, const char* file, int line);

// Throws DeviceError when status != CL_SUCCESS.
void CheckCl(cl_int status, const char* call, const std::string& what, const char* file, int line);

// Logs to stderr instead of throwing (for destructors).
void CheckClNoThrow(cl_int status, const char* call, const char* file, int line) noexcept;

}  // namespace ness::host

// NESS_CL_CHECK(status, "clEnqueueNDRangeKernel", kernel_name)
#define NESS_CL_CHECK(status, call, what) \
  ::ness::host::CheckCl((status), (call), (what), __FILE__, __LINE__)
#define NESS_CL_CHECK_NOTHROW(status, call) \
  ::ness::host::CheckClNoThrow((status), (call), __FILE__, __LINE__)
