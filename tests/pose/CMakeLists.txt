# SPDX-License-Identifier: MIT
# Tests of the relative-pose evaluation: estimators, metrics, pair lists and dataset layouts.
ness_add_test(NAME pose/pose_metrics_test SRCS pose_metrics_test.cpp)
ness_add_test(NAME pose/pose_estimators_test SRCS pose_estimators_test.cpp LIBS opencv_calib3d)
ness_add_test(NAME pose/pose_pairs_test SRCS pose_pairs_test.cpp LIBS hdf5::hdf5 opencv_calib3d)
add_executable(pose_degensac_compare_tool degensac_compare_tool.cpp)
ness_target_defaults(pose_degensac_compare_tool)
target_link_libraries(pose_degensac_compare_tool PRIVATE ness opencv_calib3d)
target_include_directories(pose_degensac_compare_tool PRIVATE ${PROJECT_SOURCE_DIR})
add_test(NAME pose/degensac_compare_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/degensac_compare_test.sh
                 $<TARGET_FILE:pose_degensac_compare_tool> ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR}/pose-venv ${CMAKE_CURRENT_BINARY_DIR}/degensac_compare)
set_tests_properties(pose/degensac_compare_test PROPERTIES LABELS "reference" TIMEOUT 900)
