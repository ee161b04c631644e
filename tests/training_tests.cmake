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
