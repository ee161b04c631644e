# SPDX-License-Identifier: MIT
# A downstream project: find_package(Ness) from an install prefix and link Ness::ness.
cmake_minimum_required(VERSION 3.18)
project(ness_consumer CXX)
find_package(Ness REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE Ness::ness)
