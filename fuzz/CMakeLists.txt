# SPDX-License-Identifier: MIT
# libFuzzer targets for the parsers (-DNESS_FUZZ=ON, clang only; docs/reliability.md, section
# Fuzzing; scripts/fuzz.sh builds and runs them). Only the sources the parsers need are compiled,
# with coverage instrumentation, ASan and UBSan, so that the build stays short. They are found by
# file name anywhere under base/, host/, libness/ and cli/, so moving a file between folders
# needs no change here.
set(NESS_FUZZ_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined
  -fno-omit-frame-pointer -g)

set(NESS_FUZZ_SOURCE_NAMES
  safetensors.cpp checkpoint.cpp npy.cpp npz.cpp pickle.cpp calibration_io.cpp atomic_file.cpp
  pose_pairs.cpp eval_result.cpp hpatches.cpp image_input.cpp bounded_read.cpp feature_arrays.cpp
  image_header.cpp jpeg_decoder.cpp hdf5_util.cpp hdf5_writer.cpp per_image_writers.cpp
  feature_io.cpp output_lock.cpp output_settings.cpp path_safety.cpp tuned_params.cpp csv.cpp
  contained_read.cpp)
file(GLOB_RECURSE NESS_FUZZ_CANDIDATES CONFIGURE_DEPENDS
  "${PROJECT_SOURCE_DIR}/base/*.cpp" "${PROJECT_SOURCE_DIR}/host/*.cpp" "${PROJECT_SOURCE_DIR}/libness/src/*.cpp"
  "${PROJECT_SOURCE_DIR}/cli/*.cpp")
set(NESS_FUZZ_SOURCES)
foreach(name IN LISTS NESS_FUZZ_SOURCE_NAMES)
  set(found)
  foreach(candidate IN LISTS NESS_FUZZ_CANDIDATES)
    get_filename_component(base "${candidate}" NAME)
    if(base STREQUAL name)
      list(APPEND found "${candidate}")
    endif()
  endforeach()
  list(LENGTH found count)
  if(NOT count EQUAL 1)
    message(FATAL_ERROR "fuzz: expected one source named ${name}, found ${count}: ${found}")
  endif()
  list(APPEND NESS_FUZZ_SOURCES ${found})
endforeach()

add_library(ness_fuzz_parsers STATIC ${NESS_FUZZ_SOURCES})
ness_target_defaults(ness_fuzz_parsers)
target_compile_options(ness_fuzz_parsers PUBLIC ${NESS_FUZZ_FLAGS})
target_compile_options(ness_fuzz_parsers PRIVATE -fsanitize=fuzzer-no-link)
# The libFuzzer convention: code that guards a production run against a crash (a read in a
# child process) lets the crash through to the fuzzer instead.
target_compile_definitions(ness_fuzz_parsers PUBLIC FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION)
target_link_options(ness_fuzz_parsers PUBLIC -fsanitize=address,undefined)
# The generated ness/version.hpp, as base/ makes it.
set(NESS_FUZZ_GENERATED_INCLUDE_DIR "${CMAKE_BINARY_DIR}/generated/include")
configure_file("${PROJECT_SOURCE_DIR}/base/version.hpp.in"
  "${NESS_FUZZ_GENERATED_INCLUDE_DIR}/ness/version.hpp" @ONLY)
target_include_directories(ness_fuzz_parsers PUBLIC
  ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/libness/include ${PROJECT_SOURCE_DIR}/base/include
  ${NESS_FUZZ_GENERATED_INCLUDE_DIR})
target_link_libraries(ness_fuzz_parsers PUBLIC
  opencv_core opencv_imgproc opencv_imgcodecs hdf5::hdf5 nlohmann_json::nlohmann_json
  ZLIB::ZLIB JPEG::JPEG CLI11::CLI11 Threads::Threads)

set(NESS_FUZZ_TARGETS
  safetensors training_checkpoint npy pickle npz npz_roundtrip calibration pose_pairs
  homography_pairs image_list image tuned_params eval_result hdf5)
foreach(target IN LISTS NESS_FUZZ_TARGETS)
  add_executable(fuzz_${target} ${target}_fuzzer.cpp)
  ness_target_defaults(fuzz_${target})
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${target} PRIVATE ness_fuzz_parsers)
endforeach()
