# SPDX-License-Identifier: MIT
# `ness devices` lists the PoCL device and marks one selected; `ness devices --device nonsense`
# fails (exit 1) with a message that lists the devices.
execute_process(COMMAND ${NESS} devices RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "ness devices failed (${rc}): ${out}${err}")
endif()
if(NOT out MATCHES "\\* #[0-9]+ " OR NOT out MATCHES "selected: #")
  message(FATAL_ERROR "ness devices output lacks the selected device:\n${out}")
endif()
execute_process(COMMAND ${NESS} devices --device nonsense RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 1)
  message(FATAL_ERROR "ness devices --device nonsense returned ${rc}, expected 1")
endif()
if(NOT err MATCHES "'nonsense' matches no OpenCL device" OR NOT err MATCHES "#0 ")
  message(FATAL_ERROR "unknown-device error does not list devices:\n${err}")
endif()
message(STATUS "ok")
