# SPDX-License-Identifier: MIT
# Tests of the relative-pose evaluation: estimators, metrics, pair lists and dataset layouts.
ness_add_test(NAME pose/pose_metrics_test SRCS pose_metrics_test.cpp)
ness_add_test(NAME pose/pose_estimators_test SRCS pose_estimators_test.cpp LIBS opencv_calib3d)
