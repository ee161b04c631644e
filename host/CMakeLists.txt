# SPDX-License-Identifier: MIT
# ness_host: the internal OpenCL runtime (devices, programs, cache, buffers, launchers).
# An object library linked into libness; never installed, never in public headers. It sees the
# base (ness_base) and itself, never libness: there is no include path to libness/include.
file(GLOB_RECURSE NESS_HOST_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
add_library(ness_host OBJECT ${NESS_HOST_SOURCES})
set_target_properties(ness_host PROPERTIES POSITION_INDEPENDENT_CODE ON)
ness_target_defaults(ness_host)
target_include_directories(ness_host PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(ness_host PUBLIC ness_base OpenCL::OpenCL ${OpenCV_LIBS} Eigen3::Eigen Threads::Threads
  nlohmann_json::nlohmann_json)
if(NESS_KERNELS_FROM_DISK)
  target_compile_definitions(ness_host PRIVATE NESS_DEFAULT_KERNEL_DIR="${PROJECT_SOURCE_DIR}/kernels")
endif()
