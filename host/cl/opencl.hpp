// SPDX-License-Identifier: MIT
// The one place that includes the Khronos C++ bindings, with the versions ness targets
// (OpenCL 1.2 API, so the same host code runs on PoCL and on GPU drivers). Exceptions of the
// bindings are off: every call's status goes through NESS_CL_CHECK (cl_error.hpp).
#pragma once

#ifndef CL_TARGET_OPENCL_VERSION
#define CL_TARGET_OPENCL_VERSION 120
#endif
#define CL_HPP_TARGET_OPENCL_VERSION 120
#define CL_HPP_MINIMUM_OPENCL_VERSION 120

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
#pragma GCC diagnostic ignored "-Wignored-attributes"
#endif
#include <CL/opencl.hpp>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
