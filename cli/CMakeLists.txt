# SPDX-License-Identifier: MIT
# The `ness` command-line tool (target ness_cli, binary bin/ness).
file(GLOB NESS_CLI_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
add_executable(ness_cli ${NESS_CLI_SOURCES})
set_target_properties(ness_cli PROPERTIES OUTPUT_NAME ness)
ness_target_defaults(ness_cli)
target_include_directories(ness_cli PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(ness_cli PRIVATE ness ness_eval CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads)
