# SPDX-License-Identifier: MIT
# Every fuzz target (fuzz/) replayed on its corpus, seeds and past failures, with the normal
# compiler: fuzz/<target>_corpus_test. In the sanitizer build this checks the corpus under ASan
# and UBSan too (docs/reliability.md, section Fuzzing).
file(GLOB NESS_FUZZ_HARNESSES CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/fuzz/*_fuzzer.cpp")
foreach(harness IN LISTS NESS_FUZZ_HARNESSES)
  get_filename_component(target "${harness}" NAME_WE)
  string(REGEX REPLACE "_fuzzer$" "" target "${target}")
  set(exe fuzz_${target}_corpus_test)
  add_executable(${exe} replay_main.cpp ${harness})
  ness_target_defaults(${exe})
  target_link_libraries(${exe} PRIVATE ness_internal hdf5::hdf5 nlohmann_json::nlohmann_json)
  if(target STREQUAL "tuned_params")
    # ReadTunedParams belongs to the command-line tool, not to libness.
    target_sources(${exe} PRIVATE "${PROJECT_SOURCE_DIR}/cli/tuned_params.cpp")
    target_link_libraries(${exe} PRIVATE CLI11::CLI11)
  endif()
  add_test(NAME fuzz/${target}_corpus_test
           COMMAND ${exe} "${PROJECT_SOURCE_DIR}/fuzz/corpus/${target}")
  set_tests_properties(fuzz/${target}_corpus_test PROPERTIES TIMEOUT 300)
endforeach()

ness_add_test(NAME fuzz/parser_regression_test SRCS parser_regression_test.cpp LIBS hdf5::hdf5)
