# SPDX-License-Identifier: MIT
# Embeds every .cl/.clh under kernels/ into ness_kernels_embedded.cpp at build time (re-run
# whenever a kernel file changes or one is added and CMake re-globs).
file(GLOB_RECURSE NESS_KERNEL_FILES CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/*.cl" "${CMAKE_CURRENT_SOURCE_DIR}/*.clh")
set(NESS_EMBEDDED_KERNELS "${CMAKE_CURRENT_BINARY_DIR}/ness_kernels_embedded.cpp")
add_custom_command(
  OUTPUT "${NESS_EMBEDDED_KERNELS}"
  COMMAND ${CMAKE_COMMAND} -DKERNEL_DIR=${CMAKE_CURRENT_SOURCE_DIR} -DOUTPUT=${NESS_EMBEDDED_KERNELS}
          -P ${PROJECT_SOURCE_DIR}/cmake/EmbedKernels.cmake
  DEPENDS ${NESS_KERNEL_FILES} ${PROJECT_SOURCE_DIR}/cmake/EmbedKernels.cmake
  COMMENT "Embedding OpenCL kernels"
  VERBATIM)
add_library(ness_kernels OBJECT "${NESS_EMBEDDED_KERNELS}")
set_target_properties(ness_kernels PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_features(ness_kernels PRIVATE cxx_std_17)
target_include_directories(ness_kernels PRIVATE ${PROJECT_SOURCE_DIR})
