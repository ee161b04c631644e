# SPDX-License-Identifier: MIT
# Tests of the relative-pose evaluation (libness/src/eval/pose/): estimators, metrics, pair lists and dataset layouts.
ness_add_test(NAME eval/pose/pose_metrics_test SRCS pose_metrics_test.cpp)
ness_add_test(NAME eval/pose/pose_estimators_test SRCS pose_estimators_test.cpp LIBS opencv_calib3d)
ness_add_test(NAME eval/pose/pose_tune_test SRCS pose_tune_test.cpp LIBS opencv_calib3d)
ness_add_test(NAME eval/pose/pose_pairs_test SRCS pose_pairs_test.cpp LIBS hdf5::hdf5 opencv_calib3d)
add_executable(pose_degensac_compare_tool degensac_compare_tool.cpp)
ness_target_defaults(pose_degensac_compare_tool)
target_link_libraries(pose_degensac_compare_tool PRIVATE ness_eval opencv_calib3d)
target_include_directories(pose_degensac_compare_tool PRIVATE ${PROJECT_SOURCE_DIR})
add_test(NAME eval/pose/degensac_compare_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/degensac_compare_test.sh
                 $<TARGET_FILE:pose_degensac_compare_tool> ${PROJECT_SOURCE_DIR}
                 ${PROJECT_BINARY_DIR}/pose-venv ${CMAKE_CURRENT_BINARY_DIR}/degensac_compare)
set_tests_properties(eval/pose/degensac_compare_test PROPERTIES LABELS "reference" TIMEOUT 900)
find_program(NESS_POSE_TEST_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT NESS_POSE_TEST_PYTHON)
  set(NESS_POSE_TEST_PYTHON /usr/bin/python3)
endif()
ness_add_test(NAME eval/pose/make_lists_test SRCS make_lists_test.cpp LIBS hdf5::hdf5)
set_property(TEST eval/pose/make_lists_test APPEND PROPERTY ENVIRONMENT
             "NESS_TEST_PYTHON=${NESS_POSE_TEST_PYTHON}")
ness_add_test(NAME eval/pose/pose_features_test SRCS pose_features_test.cpp LIBS hdf5::hdf5)
add_test(NAME eval/pose/eval_pose_cache_cli_test
         COMMAND ${NESS_POSE_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/eval_pose_cache_cli_test.py
                 $<TARGET_FILE:ness_cli> ${CMAKE_CURRENT_BINARY_DIR}/eval_pose_cache_scratch)
