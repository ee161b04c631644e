# SPDX-License-Identifier: MIT
# Google Benchmark programs: benchmarks/<unit>_benchmark.cpp -> bin/<unit>_benchmark.
file(GLOB NESS_BENCHMARKS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_benchmark.cpp")
foreach(src IN LISTS NESS_BENCHMARKS)
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  ness_target_defaults(${name})
  target_link_libraries(${name} PRIVATE ness_internal benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE NESS_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}")
endforeach()
