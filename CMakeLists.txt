# SPDX-License-Identifier: MIT
# ness: the NeSS-ST keypoint detector on OpenCL. Target-based build; every option is NESS_*.
cmake_minimum_required(VERSION 3.18)
project(ness VERSION 0.1.0 LANGUAGES C CXX)

option(NESS_BUILD_TESTS "Build the GoogleTest suite" ON)
option(NESS_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(NESS_WERROR "Treat compiler warnings as errors" OFF)
option(NESS_ENABLE_ASAN "Build with AddressSanitizer" OFF)
option(NESS_ENABLE_UBSAN "Build with UndefinedBehaviorSanitizer" OFF)
option(NESS_CLANG_TIDY "Run clang-tidy while compiling" OFF)
option(NESS_FUZZ "Build only the libFuzzer targets of the parsers (clang; fuzz/, scripts/fuzz.sh)" OFF)
set(NESS_MPI AUTO CACHE STRING
  "Data-parallel training over MPI (mpirun -np R ness train): AUTO (when found), ON or OFF")
set_property(CACHE NESS_MPI PROPERTY STRINGS AUTO ON OFF)
option(NESS_KERNELS_FROM_DISK "Default the kernel directory to this source tree's kernels/ (kernel development)" OFF)
# The Python package (docs/python.md): its nanobind extension (python/) when scikit-build-core
# builds the tree (`pip install .`), its pytest suite (python/package_test) in a tree with tests.
# OFF by default with AddressSanitizer (scripts/run_tests.sh --sanitizers): an uninstrumented
# interpreter cannot load ASan code, so no module is built or loaded there.
set(NESS_PYTHON_DEFAULT ON)
if(NESS_ENABLE_ASAN)
  set(NESS_PYTHON_DEFAULT OFF)
endif()
option(NESS_PYTHON "Build the Python extension (scikit-build-core) / register its pytest suite"
       ${NESS_PYTHON_DEFAULT})

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
# `pip install .` rebuilds through ccache when it is installed (build-python/ is persistent too).
if(SKBUILD AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(NESS_CCACHE ccache)
  if(NESS_CCACHE)
    set(CMAKE_CXX_COMPILER_LAUNCHER "${NESS_CCACHE}")
    set(CMAKE_C_COMPILER_LAUNCHER "${NESS_CCACHE}")
  endif()
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(FindDependencies)
include(NessHelpers)

if(NESS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "NESS_FUZZ needs clang (libFuzzer): CXX=clang++-14 cmake ...")
  endif()
  add_subdirectory(fuzz)
  return()
endif()

add_subdirectory(base)
add_subdirectory(kernels)
add_subdirectory(host)
add_subdirectory(libness)
add_subdirectory(cli)
if(NESS_PYTHON AND SKBUILD)
  add_subdirectory(python)
endif()
if(NESS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(NESS_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
include(NessInstall)
