# SPDX-License-Identifier: MIT
# Tests of the U-Net host side (safetensors, architecture, engine graph, NeSS model API),
# included from tests/CMakeLists.txt. Paths are relative to tests/.
ness_add_test(NAME host/nn/safetensors_test SRCS host/nn/safetensors_test.cpp)
ness_add_test(NAME host/nn/unet_arch_test SRCS host/nn/unet_arch_test.cpp)
set(UNET_REF ${CMAKE_CURRENT_SOURCE_DIR}/reference/unet_reference.cpp)
ness_add_test(NAME host/nn/unet_reference_test SRCS host/nn/unet_reference_test.cpp ${UNET_REF})
ness_add_test(NAME host/nn/unet_test SRCS host/nn/unet_test.cpp ${UNET_REF} LABELS device)
# The PyTorch cross-check: NESS_TORCH_PYTHON is a Python with torch (Debian python3-torch).
set(NESS_TORCH_PYTHON "/usr/bin/python3" CACHE FILEPATH "Python with PyTorch for the cross-check")
ness_add_test(NAME host/nn/unet_torch_test SRCS host/nn/unet_torch_test.cpp LABELS device torch)
set_tests_properties(host/nn/unet_torch_test PROPERTIES ENVIRONMENT
  "NESS_SOURCE_DIR=${PROJECT_SOURCE_DIR};NESS_TORCH_PYTHON=${NESS_TORCH_PYTHON}")
ness_add_test(NAME libness/ness_model_test SRCS libness/ness_model_test.cpp ${UNET_REF} LABELS device)
ness_add_test(NAME libness/shipped_model_test SRCS libness/shipped_model_test.cpp LABELS device)
