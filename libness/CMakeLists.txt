# SPDX-License-Identifier: MIT
# libness: the core public C++ API (headers in include/ness/*.hpp), a shared library exported as
# Ness::ness, and the evaluation API (include/ness/eval/, src/eval/), the shared library ness_eval
# (Ness::ness_eval) above it. The core's sources are src/ less src/eval/.
file(GLOB_RECURSE NESS_LIB_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
list(FILTER NESS_LIB_SOURCES EXCLUDE REGEX "/src/eval/")
file(GLOB_RECURSE NESS_EVAL_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/eval/*.cpp")
add_library(ness SHARED ${NESS_LIB_SOURCES} $<TARGET_OBJECTS:ness_base> $<TARGET_OBJECTS:ness_host>
  $<TARGET_OBJECTS:ness_kernels>)
add_library(Ness::ness ALIAS ness)
ness_target_defaults(ness)
set_target_properties(ness PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_compile_features(ness PUBLIC cxx_std_17)
# The default NeSS-ST model (ness::DefaultModelPath): the source tree's, then the installed copy.
# On ness_model.cpp alone, so that the install prefix (a temporary folder under scikit-build-core,
# whose wheel passes its own copy: docs/python.md) leaves the other command lines, and ccache's
# entries, as build/'s.
include(GNUInstallDirs)
set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/src/ness_model.cpp APPEND PROPERTY COMPILE_DEFINITIONS
  NESS_SOURCE_MODEL="${PROJECT_SOURCE_DIR}/models/ness-st.safetensors"
  NESS_INSTALLED_MODEL="${CMAKE_INSTALL_FULL_DATADIR}/ness/ness-st.safetensors")
# The kTensor sub-pixel search vectorises its square roots only without errno (it never reads it).
set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/src/subpixel_tensor.cpp APPEND PROPERTY COMPILE_OPTIONS
  -fno-math-errno)
target_include_directories(ness PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/base/include>
  $<BUILD_INTERFACE:${NESS_GENERATED_INCLUDE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(ness PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(ness
  PUBLIC opencv_core opencv_imgproc opencv_imgcodecs opencv_features2d
  PRIVATE OpenCL::OpenCL ${OpenCV_LIBS} Eigen3::Eigen Threads::Threads hdf5::hdf5 flann::flann_cpp
          nlohmann_json::nlohmann_json ZLIB::ZLIB JPEG::JPEG SQLite::SQLite3)

# Data-parallel training over MPI (libness/src/training/mpi_world.cpp, docs/training.md): Debian's
# libopenmpi-dev, used when found (NESS_MPI AUTO) or required (ON). NESS_HAVE_MPI tells tests.
set(NESS_HAVE_MPI OFF)
if(NOT NESS_MPI STREQUAL "OFF")
  find_package(MPI COMPONENTS C QUIET)
  if(MPI_C_FOUND)
    set(NESS_HAVE_MPI ON)
    target_link_libraries(ness PRIVATE MPI::MPI_C)
    target_compile_definitions(ness PRIVATE NESS_HAVE_MPI)
  elseif(NESS_MPI STREQUAL "ON")
    message(FATAL_ERROR "NESS_MPI=ON but no MPI was found: apt-get install libopenmpi-dev")
  endif()
endif()
set(NESS_HAVE_MPI ${NESS_HAVE_MPI} PARENT_SCOPE)
message(STATUS "ness: data-parallel training over MPI: ${NESS_HAVE_MPI}")

# ness_eval: the evaluation protocols, benchmark makers and reports over the core API.
add_library(ness_eval SHARED ${NESS_EVAL_SOURCES})
add_library(Ness::ness_eval ALIAS ness_eval)
ness_target_defaults(ness_eval)
set_target_properties(ness_eval PROPERTIES VERSION ${PROJECT_VERSION}
                                           SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(ness_eval PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(ness_eval
  PUBLIC ness
  PRIVATE ${OpenCV_LIBS} Eigen3::Eigen Threads::Threads hdf5::hdf5 flann::flann_cpp opengv
          nlohmann_json::nlohmann_json SQLite::SQLite3)

# ness_internal: for tests and benchmarks, both libraries plus the internal host headers.
add_library(ness_internal INTERFACE)
target_link_libraries(ness_internal INTERFACE ness ness_eval OpenCL::OpenCL ${OpenCV_LIBS} Eigen3::Eigen)
target_include_directories(ness_internal INTERFACE ${PROJECT_SOURCE_DIR})
