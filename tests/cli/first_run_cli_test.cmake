# SPDX-License-Identifier: MIT
# A first NeSS-ST run on a fresh program cache shows one line while it builds the programs and
# one while it tunes the U-Net kernels, and nothing of the compiler's (docs/engine.md section 6);
# a second run shows neither; NESS_TUNE=off stores no tuned tiles.
# -DNESS=<ness binary> -DIMAGE=<photo> -DDIR=<scratch directory>
file(REMOVE_RECURSE ${DIR})
file(MAKE_DIRECTORY ${DIR})
function(run_extract cache env_extra out_var)
  execute_process(
    COMMAND ${CMAKE_COMMAND} -E env NESS_CL_CACHE_DIR=${cache} ${env_extra}
            ${NESS} extract --detector ness-st --progress none ${IMAGE} -o ${DIR}/out.h5
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "ness extract failed (${rc}):\n${out}${err}")
  endif()
  file(REMOVE ${DIR}/out.h5)
  set(${out_var} "${err}" PARENT_SCOPE)
endfunction()
function(count_matches text pattern out_var)
  string(REGEX MATCHALL "${pattern}" hits "${text}")
  list(LENGTH hits n)
  set(${out_var} ${n} PARENT_SCOPE)
endfunction()

run_extract(${DIR}/cache "NESS_TUNE=on" first)
count_matches("${first}" "building the OpenCL programs" builds)
count_matches("${first}" "tuning the U-Net kernels" tunes)
if(NOT builds EQUAL 1 OR NOT tunes EQUAL 1)
  message(FATAL_ERROR "first run: expected one build line and one tune line, got:\n${first}")
endif()
if(first MATCHES "warning")
  message(FATAL_ERROR "first run printed compiler warnings:\n${first}")
endif()
if(NOT EXISTS ${DIR}/cache/nn_tiles.json)
  message(FATAL_ERROR "first run stored no tuned tiles in ${DIR}/cache")
endif()
run_extract(${DIR}/cache "NESS_TUNE=on" second)
if(second MATCHES "building the OpenCL programs" OR second MATCHES "tuning the U-Net")
  message(FATAL_ERROR "second run built or tuned again:\n${second}")
endif()
run_extract(${DIR}/cache-off "NESS_TUNE=off" off)
if(off MATCHES "tuning the U-Net" OR EXISTS ${DIR}/cache-off/nn_tiles.json)
  message(FATAL_ERROR "NESS_TUNE=off tuned:\n${off}")
endif()
message(STATUS "ok")
