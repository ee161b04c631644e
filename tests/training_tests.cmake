# SPDX-License-Identifier: MIT
# Tests of the training pipeline of `ness train` (host/training/), included from
# tests/CMakeLists.txt. Paths are relative to tests/.
ness_add_test(NAME host/training/job_queue_test SRCS host/training/job_queue_test.cpp)
ness_add_test(NAME host/training/batch_scheduler_test SRCS host/training/batch_scheduler_test.cpp)
ness_add_test(NAME host/training/checkpoint_test SRCS host/training/checkpoint_test.cpp)
ness_add_test(NAME host/training/training_loop_test SRCS host/training/training_loop_test.cpp)
ness_add_test(NAME host/training/online_targets_test SRCS host/training/online_targets_test.cpp LABELS device)
ness_add_test(NAME host/training/data_lists_test SRCS host/training/data_lists_test.cpp)
ness_add_test(NAME host/training/unet_trainer_test SRCS host/training/unet_trainer_test.cpp LABELS device)
ness_add_test(NAME host/training/unet_trainer_gradient_test SRCS host/training/unet_trainer_gradient_test.cpp LABELS device)
ness_add_test(NAME libness/training_test SRCS libness/training_test.cpp LABELS device)
