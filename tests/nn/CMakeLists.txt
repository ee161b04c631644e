# SPDX-License-Identifier: MIT
# Tests of the NeSS U-Net kernels (kernels/nn, host/launch/nn) against tests/reference.
set(NN_REF ${CMAKE_CURRENT_SOURCE_DIR}/../reference/nn_reference.cpp)
foreach(unit conv3x3 conv_transpose2x2 batchnorm maxpool elementwise sampling loss_adam)
  ness_add_test(NAME nn/${unit}_test SRCS ${unit}_test.cpp ${NN_REF} LABELS device)
endforeach()
