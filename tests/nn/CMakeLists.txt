# SPDX-License-Identifier: MIT
# Tests of the NeSS U-Net kernels (kernels/nn, host/launch/nn) against tests/reference.
set(NN_REF ${CMAKE_CURRENT_SOURCE_DIR}/../reference/nn_reference.cpp)
ness_add_test(NAME nn/conv3x3_test SRCS conv3x3_test.cpp ${NN_REF} LABELS device)
