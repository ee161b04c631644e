# SPDX-License-Identifier: MIT
# Evaluation tests (libness/src/eval/, target ness_eval): metrics, list parsing, benchmark maker, reports.
ness_add_test(NAME eval/homography_metrics_test SRCS homography_metrics_test.cpp)
ness_add_test(NAME eval/hpatches_test SRCS hpatches_test.cpp)
ness_add_test(NAME eval/graf_test SRCS graf_test.cpp LABELS device)
ness_add_test(NAME eval/eval_features_test SRCS eval_features_test.cpp LABELS device)
ness_add_test(NAME eval/benchmark_maker_test SRCS benchmark_maker_test.cpp)
ness_add_test(NAME eval/report_test SRCS report_test.cpp)
ness_add_test(NAME eval/sfm/pose_alignment_test SRCS sfm/pose_alignment_test.cpp)
ness_add_test(NAME eval/sfm/colmap_text_test SRCS sfm/colmap_text_test.cpp)
ness_add_test(NAME eval/sfm/sfm_benchmark_test SRCS sfm/sfm_benchmark_test.cpp)
ness_add_test(NAME eval/sfm/sfm_eval_test SRCS sfm/sfm_eval_test.cpp LABELS device)
ness_add_test(NAME eval/model_analysis_test SRCS model_analysis_test.cpp)
add_subdirectory(pose)
if(NESS_ENABLE_ASAN)
  # LeakSanitizer's tracer crashes at the exit-time scan of this process ("Tracer caught signal
  # 11", as nn/elementwise_test) after every test has passed: the OpenCV detectors run on OpenCV's
  # worker threads next to PoCL's. Address and UB checks stay on.
  set_property(TEST eval/eval_features_test APPEND PROPERTY ENVIRONMENT
               "ASAN_OPTIONS=detect_leaks=0:abort_on_error=0")
endif()
