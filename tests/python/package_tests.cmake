# SPDX-License-Identifier: MIT
# The Python package's pytest suite (tests/python/package/, docs/python.md), included from
# tests/CMakeLists.txt when NESS_PYTHON is ON. It runs in NESS_PYTHON_VENV, the venv of
# scripts/setup_python_venv.sh, which `pip install .`s the package (scripts/run_tests.sh runs it
# before ctest; a missing venv fails the test). The tree's `ness` binary is the reference the
# Python results must equal. The sanitizer build sets NESS_PYTHON=OFF: no module is built or
# loaded under ASan.
set(NESS_PYTHON_VENV "${PROJECT_SOURCE_DIR}/build/python-venv" CACHE PATH
    "Venv with the ness Python package installed (scripts/setup_python_venv.sh)")
add_test(NAME python/package_test
         COMMAND ${NESS_PYTHON_VENV}/bin/python -m pytest -q -p no:cacheprovider
                 --basetemp=${CMAKE_CURRENT_BINARY_DIR}/python_package_scratch
                 ${CMAKE_CURRENT_SOURCE_DIR}/python/package)
set_tests_properties(python/package_test PROPERTIES LABELS "device;python" TIMEOUT 900
  ENVIRONMENT "NESS_CLI=$<TARGET_FILE:ness_cli>;NESS_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
# The examples (examples/README.md): the Python one in the same venv (with pycolmap), the
# command-line one with the tree's binary and Debian's colmap.
add_test(NAME examples/examples_test
         COMMAND ${NESS_CLI_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/examples/examples_test.py
                 $<TARGET_FILE:ness_cli> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/examples_scratch ${NESS_PYTHON_VENV}/bin/python)
set_tests_properties(examples/examples_test PROPERTIES LABELS "device;python" TIMEOUT 1800)
# ness.hloc.NeSS with torch tensors (Debian's python3-torch; the venv has no torch).
add_test(NAME python/hloc_torch_test
         COMMAND ${NESS_TORCH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/hloc_torch_check.py
                 ${NESS_PYTHON_VENV}/bin/python)
set_tests_properties(python/hloc_torch_test PROPERTIES LABELS "device;python;torch")
