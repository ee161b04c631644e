# SPDX-License-Identifier: MIT
# Warning, sanitizer and clang-tidy settings applied per target, and ness_add_test().

add_library(ness_build_flags INTERFACE)
target_compile_features(ness_build_flags INTERFACE cxx_std_17)
target_compile_options(ness_build_flags INTERFACE -Wall -Wextra -Wpedantic -Wno-missing-field-initializers)
if(NESS_WERROR)
  target_compile_options(ness_build_flags INTERFACE -Werror)
endif()
if(NESS_ENABLE_ASAN)
  target_compile_options(ness_build_flags INTERFACE -fsanitize=address -fno-omit-frame-pointer)
  target_link_options(ness_build_flags INTERFACE -fsanitize=address)
endif()
if(NESS_ENABLE_UBSAN)
  target_compile_options(ness_build_flags INTERFACE -fsanitize=undefined -fno-sanitize-recover=undefined)
  target_link_options(ness_build_flags INTERFACE -fsanitize=undefined)
endif()
if(NESS_CLANG_TIDY)
  find_program(NESS_CLANG_TIDY_EXE NAMES clang-tidy-14 clang-tidy REQUIRED)
  set(NESS_CLANG_TIDY_COMMAND "${NESS_CLANG_TIDY_EXE}")
endif()

# ness_target_defaults(target): the project's flags (private to the target).
function(ness_target_defaults target)
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:ness_build_flags>)
  if(NESS_CLANG_TIDY)
    set_target_properties(${target} PROPERTIES CXX_CLANG_TIDY "${NESS_CLANG_TIDY_COMMAND}")
  endif()
endfunction()

# ness_add_test(NAME area/unit_test SRCS ... [LIBS ...] [LABELS ...])
# One executable per test file; CTest name is area/unit_test; label `device` for tests that need
# an OpenCL device (select with `ctest -L device`, skip with `ctest -LE device`).
function(ness_add_test)
  cmake_parse_arguments(T "" "NAME" "SRCS;LIBS;LABELS" ${ARGN})
  string(REPLACE "/" "_" exe "${T_NAME}")
  add_executable(${exe} ${T_SRCS})
  ness_target_defaults(${exe})
  target_link_libraries(${exe} PRIVATE ness_test_main ${T_LIBS})
  add_test(NAME ${T_NAME} COMMAND ${exe})
  set_tests_properties(${T_NAME} PROPERTIES LABELS "${T_LABELS}" TIMEOUT 1200
    ENVIRONMENT "NESS_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()
