# SPDX-License-Identifier: MIT
# ness_base: what every layer may use: the error hierarchy and the device types (public headers
# in include/ness/, installed with libness's), the generated version header, and the internal
# io / util helpers (io/, util/). An object library linked into libness, like ness_host.
set(NESS_GENERATED_INCLUDE_DIR "${CMAKE_BINARY_DIR}/generated/include" CACHE INTERNAL "")
configure_file(version.hpp.in "${NESS_GENERATED_INCLUDE_DIR}/ness/version.hpp" @ONLY)
file(GLOB_RECURSE NESS_BASE_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
add_library(ness_base OBJECT ${NESS_BASE_SOURCES})
set_target_properties(ness_base PROPERTIES POSITION_INDEPENDENT_CODE ON)
ness_target_defaults(ness_base)
target_include_directories(ness_base PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${NESS_GENERATED_INCLUDE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_compile_features(ness_base PUBLIC cxx_std_17)
