# SPDX-License-Identifier: MIT
# `ness tune` on a tiny problem stores the winners in <cache dir>/nn_tiles.json and reports
# them; an unknown --profile fails (exit 1) with a message naming it. Needs -DNESS, -DDIR.
file(REMOVE_RECURSE ${DIR})
execute_process(COMMAND ${NESS} tune --width 20 --height 8 --repeats 1 --quiet --profile cpu
                        --cache-dir ${DIR}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "ness tune failed (${rc}): ${out}${err}")
endif()
if(NOT out MATCHES "profile: cpu" OR NOT out MATCHES "conv_owb=" OR NOT out MATCHES "saved: ")
  message(FATAL_ERROR "ness tune output lacks the winners:\n${out}")
endif()
file(READ ${DIR}/nn_tiles.json json)
if(NOT json MATCHES "ness-nn-tiles-v1" OR NOT json MATCHES "\"conv_owb\"")
  message(FATAL_ERROR "nn_tiles.json lacks the entry:\n${json}")
endif()
execute_process(COMMAND ${NESS} tune --profile fpga --no-save
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "fpga")
  message(FATAL_ERROR "ness tune --profile fpga returned ${rc}: ${err}")
endif()
message(STATUS "ok")
