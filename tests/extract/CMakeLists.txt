# SPDX-License-Identifier: MIT
# Tests of `ness extract` and its library parts: image inputs, feature writers (read back with
# the HDF5 C API and with Debian's python3-h5py / python3-numpy), and the extraction pipeline.
find_program(NESS_TEST_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT NESS_TEST_PYTHON)
  set(NESS_TEST_PYTHON /usr/bin/python3)
endif()

ness_add_test(NAME extract/image_input_test SRCS image_input_test.cpp)
ness_add_test(NAME extract/feature_io_test SRCS feature_io_test.cpp LIBS hdf5::hdf5)
ness_add_test(NAME extract/float16_test SRCS float16_test.cpp)
set_property(TEST extract/feature_io_test APPEND PROPERTY ENVIRONMENT
             "NESS_TEST_PYTHON=${NESS_TEST_PYTHON}")
ness_add_test(NAME extract/colmap_db_writer_test SRCS colmap_db_writer_test.cpp
              LIBS SQLite::SQLite3)
ness_add_test(NAME extract/extraction_test SRCS extraction_test.cpp)
ness_add_test(NAME extract/extraction_workers_test SRCS extraction_workers_test.cpp)
ness_add_test(NAME extract/contained_read_test SRCS contained_read_test.cpp)
ness_add_test(NAME extract/shard_test SRCS shard_test.cpp)
ness_add_test(NAME extract/feature_merge_test SRCS feature_merge_test.cpp LIBS hdf5::hdf5)

# End to end: the ness binary on the bundled image, outputs read back with h5py / numpy.
add_test(NAME extract/extract_cli_test
         COMMAND ${NESS_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/extract_cli_test.py
                 $<TARGET_FILE:ness_cli> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_scratch)
set_tests_properties(extract/extract_cli_test PROPERTIES LABELS device TIMEOUT 600)
if(NESS_ENABLE_ASAN)
  # LeakSanitizer's exit-time scan hits a fatal error ("LeakSanitizer has encountered a fatal
  # error") in the multi-threaded `ness extract` process on this platform, which turns exit 0 into
  # 1. Address and UB checks stay on for the binary; leak checks of the same library code run in
  # extract/extraction_test and the other GoogleTest executables.
  set_property(TEST extract/extract_cli_test APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=detect_leaks=0:abort_on_error=0")
endif()

# `ness extract --shard K/N` and `ness merge` end to end (shi-tomasi on small images).
add_test(NAME extract/shard_cli_test
         COMMAND ${NESS_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/shard_cli_test.py
                 $<TARGET_FILE:ness_cli> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/shard_scratch)
set_tests_properties(extract/shard_cli_test PROPERTIES LABELS device TIMEOUT 600)
if(NESS_ENABLE_ASAN)
  # As extract/extract_cli_test.
  set_property(TEST extract/shard_cli_test APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=detect_leaks=0:abort_on_error=0")
endif()

# `ness extract --device 0,0 / all` (several runtimes) against one device, image for image.
add_test(NAME extract/multi_device_cli_test
         COMMAND ${NESS_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/multi_device_cli_test.py
                 $<TARGET_FILE:ness_cli> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/multi_device_scratch)
set_tests_properties(extract/multi_device_cli_test PROPERTIES LABELS device TIMEOUT 600)
if(NESS_ENABLE_ASAN)
  # As extract/extract_cli_test.
  set_property(TEST extract/multi_device_cli_test APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=detect_leaks=0:abort_on_error=0")
endif()

# Hostile inputs and options: clear errors (rc 1) instead of crashes, hangs or data loss.
add_test(NAME extract/extract_reliability_cli_test
         COMMAND ${NESS_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/extract_reliability_cli_test.py
                 $<TARGET_FILE:ness_cli> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/reliability_scratch)
set_tests_properties(extract/extract_reliability_cli_test PROPERTIES LABELS device TIMEOUT 900)
if(NESS_ENABLE_ASAN)
  # As extract/extract_cli_test; the memory-limit case cannot run with ASan's shadow memory.
  set_property(TEST extract/extract_reliability_cli_test APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=detect_leaks=0:abort_on_error=0" "NESS_TEST_NO_RLIMIT=1")
endif()
