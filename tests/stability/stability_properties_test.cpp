// SPDX-License-Identifier: MIT
// Properties of SS on synthetic images (placeholder, filled below).
#include <gtest/gtest.h>
