# SPDX-License-Identifier: MIT
# Every third-party dependency is found here, once, and used only through imported targets.
# All come from Debian 12 packages (scripts/install_deps.sh).
find_package(OpenCL REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(ZLIB REQUIRED)
find_package(JPEG REQUIRED)  # libjpeg(-turbo), the library OpenCV decodes JPEG with
find_package(flann REQUIRED)
find_package(opengv REQUIRED)
find_package(SQLite3 REQUIRED)
if(NESS_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(NESS_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
