# SPDX-License-Identifier: MIT
# Tests of the NeSS U-Net kernels (kernels/nn, host/launch/nn) against tests/reference.
set(NN_REF ${CMAKE_CURRENT_SOURCE_DIR}/../reference/nn_reference.cpp)
foreach(unit nn_context conv3x3 conv_transpose2x2 batchnorm maxpool elementwise sampling loss_adam)
  ness_add_test(NAME nn/${unit}_test SRCS ${unit}_test.cpp ${NN_REF} LABELS device)
endforeach()
ness_add_test(NAME nn/nn_tuning_test SRCS nn_tuning_test.cpp LABELS device)
add_test(NAME cli/tune_cli_test COMMAND ${CMAKE_COMMAND} -DNESS=$<TARGET_FILE:ness_cli>
         -DDIR=${CMAKE_CURRENT_BINARY_DIR}/tune_cli_test
         -P ${CMAKE_CURRENT_SOURCE_DIR}/../cli/tune_cli_test.cmake)
set_tests_properties(cli/tune_cli_test PROPERTIES LABELS device)
