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
if(NESS_ENABLE_ASAN)
  # LeakSanitizer's tracer crashes in this process ("Tracer caught signal 11" on a bogus dynamic
  # TLS entry of the main thread, "DTLS 18 at 0x23e7-..."), 9 of 10 runs, after every test has
  # passed. Address and UB checks stay on; the same kernels' host code is leak-checked by the
  # other nn tests.
  # nn/maxpool_test hit the same crash in both tries of a sanitizer run on an AMD EPYC machine.
  set_property(TEST nn/elementwise_test nn/maxpool_test APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=detect_leaks=0:abort_on_error=0")
endif()
