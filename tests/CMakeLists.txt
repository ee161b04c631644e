# SPDX-License-Identifier: MIT
# The GoogleTest suite. Test files mirror the source tree: tests/<area>/<unit>_test.cpp.
# Tests that need an OpenCL device carry the label `device`.
add_library(ness_test_main STATIC test_main.cpp)
ness_target_defaults(ness_test_main)
target_link_libraries(ness_test_main PUBLIC ness_internal GTest::gtest GTest::gmock)
target_include_directories(ness_test_main PUBLIC ${PROJECT_SOURCE_DIR})

add_test(NAME layers_test COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}
         -P ${CMAKE_CURRENT_SOURCE_DIR}/layers_test.cmake)
ness_add_test(NAME base/progress_test SRCS base/progress_test.cpp)
ness_add_test(NAME host/sha256_test SRCS host/sha256_test.cpp)
ness_add_test(NAME host/cl_error_test SRCS host/cl_error_test.cpp)
ness_add_test(NAME host/kernel_registry_test SRCS host/kernel_registry_test.cpp)
ness_add_test(NAME host/device_selection_test SRCS host/device_selection_test.cpp LABELS device)
ness_add_test(NAME host/program_cache_test SRCS host/program_cache_test.cpp LABELS device)
ness_add_test(NAME host/buffer_test SRCS host/buffer_test.cpp LABELS device)
ness_add_test(NAME kernels/compile_all_test SRCS kernels/compile_all_test.cpp LABELS device)
ness_add_test(NAME libness/selfcheck_test SRCS libness/selfcheck_test.cpp LABELS device)
ness_add_test(NAME libness/matching_test SRCS libness/matching_test.cpp)
add_test(NAME cli/devices_cli_test COMMAND ${CMAKE_COMMAND} -DNESS=$<TARGET_FILE:ness_cli>
         -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/devices_cli_test.cmake)
set_tests_properties(cli/devices_cli_test PROPERTIES LABELS device)
add_test(NAME cli/first_run_cli_test COMMAND ${CMAKE_COMMAND} -DNESS=$<TARGET_FILE:ness_cli>
         -DIMAGE=${PROJECT_SOURCE_DIR}/data/images/building.jpg
         -DDIR=${CMAKE_CURRENT_BINARY_DIR}/cli/first_run_cli_test
         -P ${CMAKE_CURRENT_SOURCE_DIR}/cli/first_run_cli_test.cmake)
set_tests_properties(cli/first_run_cli_test PROPERTIES LABELS device)
# Hostile options and files for the commands other than `ness extract` (Debian's python3, which
# has numpy).
find_program(NESS_CLI_TEST_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT NESS_CLI_TEST_PYTHON)
  set(NESS_CLI_TEST_PYTHON /usr/bin/python3)
endif()
add_test(NAME cli/reliability_cli_test
         COMMAND ${NESS_CLI_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cli/reliability_cli_test.py
                 $<TARGET_FILE:ness_cli> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/cli_reliability_scratch)
set_tests_properties(cli/reliability_cli_test PROPERTIES LABELS device TIMEOUT 900)
if(NESS_ENABLE_ASAN)
  # As extract/extract_cli_test: LeakSanitizer's exit-time scan fails in multi-threaded runs.
  set_property(TEST cli/reliability_cli_test APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=detect_leaks=0:abort_on_error=0")
endif()
add_subdirectory(detector)
add_subdirectory(fuzz)
add_subdirectory(stability)
add_subdirectory(extract)
add_subdirectory(match)
add_subdirectory(eval)
add_subdirectory(nn)
include(${CMAKE_CURRENT_SOURCE_DIR}/unet_tests.cmake)
include(${CMAKE_CURRENT_SOURCE_DIR}/training_tests.cmake)
if(NESS_PYTHON)
  include(${CMAKE_CURRENT_SOURCE_DIR}/python/package_tests.cmake)
endif()
# The consumer is built with the same sanitizers as this tree (an instrumented libness needs them).
set(NESS_CONSUMER_FLAGS "")
if(NESS_ENABLE_ASAN)
  string(APPEND NESS_CONSUMER_FLAGS " -fsanitize=address")
endif()
if(NESS_ENABLE_UBSAN)
  string(APPEND NESS_CONSUMER_FLAGS " -fsanitize=undefined")
endif()
add_test(NAME package/find_package_test COMMAND ${CMAKE_COMMAND} -DBUILD=${CMAKE_BINARY_DIR}
         "-DFLAGS=${NESS_CONSUMER_FLAGS}"
         -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/package/consumer
         -DWORK=${CMAKE_CURRENT_BINARY_DIR}/package_test
         -P ${CMAKE_CURRENT_SOURCE_DIR}/package/find_package_test.cmake)
set_tests_properties(package/find_package_test PROPERTIES LABELS device TIMEOUT 600)
