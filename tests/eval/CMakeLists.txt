# SPDX-License-Identifier: MIT
# Evaluation tests: matching, metrics, list parsing, benchmark maker, reports.
ness_add_test(NAME eval/matching_test SRCS matching_test.cpp)
