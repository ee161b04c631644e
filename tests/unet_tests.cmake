# SPDX-License-Identifier: MIT
# Tests of the U-Net host side (safetensors, architecture, engine graph, NeSS model API),
# included from tests/CMakeLists.txt. Paths are relative to tests/.
ness_add_test(NAME host/nn/safetensors_test SRCS host/nn/safetensors_test.cpp)
ness_add_test(NAME host/nn/unet_arch_test SRCS host/nn/unet_arch_test.cpp)
set(UNET_REF ${CMAKE_CURRENT_SOURCE_DIR}/reference/unet_reference.cpp)
ness_add_test(NAME host/nn/unet_reference_test SRCS host/nn/unet_reference_test.cpp ${UNET_REF})
