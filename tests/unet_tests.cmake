# SPDX-License-Identifier: MIT
# Tests of the U-Net host side (safetensors, architecture, engine graph, NeSS model API),
# included from tests/CMakeLists.txt. Paths are relative to tests/.
ness_add_test(NAME host/nn/safetensors_test SRCS host/nn/safetensors_test.cpp)
ness_add_test(NAME host/nn/unet_arch_test SRCS host/nn/unet_arch_test.cpp)
set(UNET_REF ${CMAKE_CURRENT_SOURCE_DIR}/reference/unet_reference.cpp)
ness_add_test(NAME host/nn/unet_reference_test SRCS host/nn/unet_reference_test.cpp ${UNET_REF})
ness_add_test(NAME host/nn/unet_test SRCS host/nn/unet_test.cpp ${UNET_REF} LABELS device)
ness_add_test(NAME host/nn/unet_data_parallel_test SRCS host/nn/unet_data_parallel_test.cpp
              LIBS Threads::Threads
              LABELS device)
# The PyTorch cross-check: NESS_TORCH_PYTHON is a Python with torch (Debian python3-torch).
set(NESS_TORCH_PYTHON "/usr/bin/python3" CACHE FILEPATH "Python with PyTorch for the cross-check")
ness_add_test(NAME host/nn/unet_torch_test SRCS host/nn/unet_torch_test.cpp LABELS device torch)
set_tests_properties(host/nn/unet_torch_test PROPERTIES ENVIRONMENT
  "NESS_SOURCE_DIR=${PROJECT_SOURCE_DIR};NESS_TORCH_PYTHON=${NESS_TORCH_PYTHON}")
ness_add_test(NAME libness/ness_model_test SRCS libness/ness_model_test.cpp ${UNET_REF} LABELS device)
ness_add_test(NAME libness/shipped_model_test SRCS libness/shipped_model_test.cpp LABELS device)
# The ONNX export (docs/engine.md section 8) on graf1.png against the engine's map and PyTorch:
# Debian's python3-torch exports, onnxruntime of NESS_ONNX_PYTHON runs the graph (Debian 12 has
# no ONNX runtime; scripts/run_tests.sh makes build/onnx-venv with scripts/setup_onnx_venv.sh).
set(NESS_ONNX_PYTHON "${PROJECT_SOURCE_DIR}/build/onnx-venv/bin/python" CACHE FILEPATH
    "Python with onnxruntime for the ONNX export test")
add_test(NAME python/onnx_export_test
         COMMAND ${NESS_TORCH_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/onnx_export_test.py
                 $<TARGET_FILE:ness_cli> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/onnx_export_scratch ${NESS_ONNX_PYTHON})
set_tests_properties(python/onnx_export_test PROPERTIES LABELS "device;torch;onnx" TIMEOUT 900)
if(NESS_ENABLE_ASAN)
  # As cli/reliability_cli_test: LeakSanitizer's exit-time scan fails in multi-threaded runs.
  set_property(TEST python/onnx_export_test APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=detect_leaks=0:abort_on_error=0")
endif()
