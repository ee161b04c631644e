# SPDX-License-Identifier: MIT
# Installs libness, its public headers and the `ness` binary, and exports the package so that
# another project can `find_package(Ness)` and link `Ness::ness`.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

install(TARGETS ness ness_eval EXPORT NessTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS ness_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/models/ness-st.safetensors ${PROJECT_SOURCE_DIR}/models/README.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/ness)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/base/include/ness ${PROJECT_SOURCE_DIR}/libness/include/ness
        ${NESS_GENERATED_INCLUDE_DIR}/ness DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT NessTargets NAMESPACE Ness:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Ness)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/NessConfig.cmake.in
  ${CMAKE_BINARY_DIR}/NessConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Ness)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/NessConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_BINARY_DIR}/NessConfig.cmake ${CMAKE_BINARY_DIR}/NessConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Ness)
