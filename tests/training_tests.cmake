# SPDX-License-Identifier: MIT
# Tests of the training pipeline of `ness train` (libness/src/training/), included from
# tests/CMakeLists.txt. Paths are relative to tests/.
ness_add_test(NAME libness/training/job_queue_test SRCS libness/training/job_queue_test.cpp)
ness_add_test(NAME libness/training/batch_scheduler_test SRCS libness/training/batch_scheduler_test.cpp)
ness_add_test(NAME libness/training/checkpoint_test SRCS libness/training/checkpoint_test.cpp)
ness_add_test(NAME libness/training/training_loop_test SRCS libness/training/training_loop_test.cpp)
ness_add_test(NAME libness/training/online_targets_test SRCS libness/training/online_targets_test.cpp LABELS device)
ness_add_test(NAME libness/training/data_lists_test SRCS libness/training/data_lists_test.cpp)
ness_add_test(NAME libness/training/unet_trainer_test SRCS libness/training/unet_trainer_test.cpp LABELS device)
ness_add_test(NAME libness/training/unet_trainer_gradient_test SRCS libness/training/unet_trainer_gradient_test.cpp LABELS device)
ness_add_test(NAME libness/training_test SRCS libness/training_test.cpp LABELS device)
# Data-parallel `ness train` under mpirun (docs/training.md), when this build has MPI; without
# it, `ness train` started as one of several ranks must refuse (R copies would overwrite each
# other's checkpoints).
find_program(NESS_MPIRUN NAMES mpirun)
if(NESS_HAVE_MPI AND NESS_MPIRUN)
  add_test(NAME libness/training/data_parallel_cli_test
           COMMAND ${NESS_CLI_TEST_PYTHON}
                   ${CMAKE_CURRENT_SOURCE_DIR}/libness/training/data_parallel_cli_test.py
                   $<TARGET_FILE:ness_cli> ${PROJECT_SOURCE_DIR}
                   ${CMAKE_CURRENT_BINARY_DIR}/data_parallel_scratch ${NESS_MPIRUN})
  set_tests_properties(libness/training/data_parallel_cli_test PROPERTIES LABELS device
                       TIMEOUT 1200 RUN_SERIAL TRUE)
else()
  add_test(NAME libness/training/no_mpi_cli_test
           COMMAND ${CMAKE_COMMAND} -DNESS=$<TARGET_FILE:ness_cli>
                   -DDIR=${CMAKE_CURRENT_BINARY_DIR}/no_mpi_scratch
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/libness/training/no_mpi_cli_test.cmake)
endif()
