# SPDX-License-Identifier: MIT
# Detector tests: kernels vs the naive references, the public Detector and descriptors.
set(NESS_DETECTOR_REF ${CMAKE_CURRENT_SOURCE_DIR}/../reference/detector_reference.cpp)
ness_add_test(NAME detector/shi_tomasi_kernels_test
              SRCS shi_tomasi_kernels_test.cpp ${NESS_DETECTOR_REF} LABELS device)
ness_add_test(NAME detector/detector_test SRCS detector_test.cpp ${NESS_DETECTOR_REF} LABELS device)
ness_add_test(NAME detector/subpixel_test SRCS subpixel_test.cpp ${NESS_DETECTOR_REF} LABELS device)
ness_add_test(NAME detector/descriptor_test SRCS descriptor_test.cpp)
ness_add_test(NAME detector/opencv_min_eigen_test SRCS opencv_min_eigen_test.cpp ${NESS_DETECTOR_REF} LABELS device)
