# SPDX-License-Identifier: MIT
# ness_base: what every layer may use (the error hierarchy, the device types). Header-only; its
# public headers (include/ness/) are installed with libness's.
add_library(ness_base INTERFACE)
target_include_directories(ness_base INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_compile_features(ness_base INTERFACE cxx_std_17)
