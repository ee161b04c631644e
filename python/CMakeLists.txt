# SPDX-License-Identifier: MIT
# The Python package `ness` (docs/python.md): the nanobind extension ness._ness over the public
# C++ API, built by scikit-build-core (`pip install .`, pyproject.toml). Everything the wheel holds
# is installed in the component `python` (the only one pyproject.toml installs): the extension, the
# pure-Python modules (python/ness, listed by wheel.packages), libness and libness_eval next to
# them, the `ness` binary of `python -m ness` and the shipped NeSS-ST model.
find_package(Python 3.8 REQUIRED COMPONENTS Interpreter Development.Module)
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT
                RESULT_VARIABLE nanobind_found)
if(NOT nanobind_found EQUAL 0)
  message(FATAL_ERROR "NESS_PYTHON needs nanobind in ${Python_EXECUTABLE} (pip install nanobind)")
endif()
find_package(nanobind CONFIG REQUIRED)

file(GLOB NESS_PYTHON_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
nanobind_add_module(_ness NB_STATIC ${NESS_PYTHON_SOURCES})
ness_target_defaults(_ness)
target_include_directories(_ness PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(_ness PRIVATE ness)
# The wheel's layout: ness/_ness*.so, ness/libness.so.0, ness/libness_eval.so.0, ness/bin/ness.
set_target_properties(_ness PROPERTIES INSTALL_RPATH "$ORIGIN")
set_target_properties(ness_cli PROPERTIES INSTALL_RPATH "$ORIGIN/..")
# A wheel cannot hold symbolic links (each would be a second copy): one file per library,
# libness.so.0, named by its SONAME.
set_target_properties(ness ness_eval PROPERTIES VERSION ${PROJECT_VERSION_MAJOR})
install(TARGETS _ness LIBRARY DESTINATION ness COMPONENT python)
install(TARGETS ness ness_eval LIBRARY DESTINATION ness NAMELINK_SKIP COMPONENT python)
install(TARGETS ness_cli RUNTIME DESTINATION ness/bin COMPONENT python)
install(FILES ${PROJECT_SOURCE_DIR}/models/ness-st.safetensors ${PROJECT_SOURCE_DIR}/models/README.md
        DESTINATION ness/models COMPONENT python)
