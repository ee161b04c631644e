# SPDX-License-Identifier: MIT
# A `ness` built without MPI, started as one of two ranks (the launcher's environment), refuses
# to train instead of running two independent copies into one output folder.
# Usage: cmake -DNESS=... -DDIR=... -P no_mpi_cli_test.cmake
file(REMOVE_RECURSE "${DIR}")
file(MAKE_DIRECTORY "${DIR}/images")
execute_process(COMMAND ${CMAKE_COMMAND} -E env OMPI_COMM_WORLD_SIZE=2 OMPI_COMM_WORLD_RANK=0
                        ${NESS} train --train-list ${DIR}/images --output ${DIR}/out
                        --iterations 1
                RESULT_VARIABLE rc ERROR_VARIABLE err OUTPUT_VARIABLE out)
if(NOT rc EQUAL 1)
  message(FATAL_ERROR "expected exit status 1, got ${rc}: ${err}")
endif()
if(NOT err MATCHES "built without MPI")
  message(FATAL_ERROR "expected the 'built without MPI' error, got: ${err}")
endif()
if(EXISTS "${DIR}/out/checkpoint.safetensors")
  message(FATAL_ERROR "a checkpoint was written")
endif()
