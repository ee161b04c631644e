# SPDX-License-Identifier: MIT
# Tests of `ness match` and its library parts (ness/match_features.hpp): pair lists, matching
# synthetic features (read back with the HDF5 C API), and the binary end to end on extracted
# features, read back with Debian's python3-h5py as hloc reads matches.
find_program(NESS_MATCH_TEST_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT NESS_MATCH_TEST_PYTHON)
  set(NESS_MATCH_TEST_PYTHON /usr/bin/python3)
endif()

ness_add_test(NAME match/match_features_test SRCS match_features_test.cpp LIBS hdf5::hdf5)
ness_add_test(NAME match/colmap_db_matches_test SRCS colmap_db_matches_test.cpp
              LIBS SQLite::SQLite3)

add_test(NAME match/match_cli_test
         COMMAND ${NESS_MATCH_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/match_cli_test.py
                 $<TARGET_FILE:ness_cli> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli_scratch)
set_tests_properties(match/match_cli_test PROPERTIES LABELS device TIMEOUT 600)
if(NESS_ENABLE_ASAN)
  # As extract/extract_cli_test: LeakSanitizer's exit-time scan fails in multi-threaded runs.
  set_property(TEST match/match_cli_test APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=detect_leaks=0:abort_on_error=0")
endif()

# Through a COLMAP database: ness extract --format colmap-db, ness match --database, then the real
# COLMAP 3.8 mapper (Debian's `colmap`, headless) reconstructs the scene.
add_test(NAME match/colmap_db_cli_test
         COMMAND ${NESS_MATCH_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/colmap_db_cli_test.py
                 $<TARGET_FILE:ness_cli> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/colmap_db_scratch)
set_tests_properties(match/colmap_db_cli_test PROPERTIES LABELS device TIMEOUT 900)
if(NESS_ENABLE_ASAN)
  set_property(TEST match/colmap_db_cli_test APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=detect_leaks=0:abort_on_error=0")
endif()
