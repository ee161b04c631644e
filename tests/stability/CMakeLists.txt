# SPDX-License-Identifier: MIT
# Stability score engine tests (docs/algorithm.md section 5): sampler, kernels vs the double reference,
# properties, the public scorer. The reference lives in tests/reference/.
add_library(ness_stability_reference STATIC ../reference/stability_reference.cpp)
ness_target_defaults(ness_stability_reference)
target_link_libraries(ness_stability_reference PUBLIC opencv_core)
target_include_directories(ness_stability_reference PUBLIC ${PROJECT_SOURCE_DIR})

ness_add_test(NAME stability/homography_sampler_test SRCS homography_sampler_test.cpp)
ness_add_test(NAME stability/stability_kernel_test SRCS stability_kernel_test.cpp
              LIBS ness_stability_reference LABELS device)
ness_add_test(NAME stability/stability_properties_test SRCS stability_properties_test.cpp
              LIBS ness_stability_reference LABELS device)
ness_add_test(NAME stability/stability_scorer_test SRCS stability_scorer_test.cpp
              LIBS ness_stability_reference LABELS device)
ness_add_test(NAME stability/stability_detector_test SRCS stability_detector_test.cpp
              LABELS device)
