// SPDX-License-Identifier: MIT
// FloatToHalf (libness/src/io/float16.hpp) against a decoder of all 65536 binary16 values in
// double: every value round-trips, midpoints between neighbours round to the even one, values
// just off a midpoint round to the nearer one, and the edges (overflow, subnormals, signed
// zero, NaN) are NumPy's.
#include "libness/src/io/float16.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace ness::io {
namespace {

double HalfToDouble(uint16_t h) {
  const int sign = h >> 15, exponent = (h >> 10) & 0x1f, mantissa = h & 0x3ff;
  double v;
  if (exponent == 0) {
    v = std::ldexp(double(mantissa), -24);
  } else if (exponent == 31) {
    v = mantissa ? std::numeric_limits<double>::quiet_NaN() : HUGE_VAL;
  } else {
    v = std::ldexp(double(1024 + mantissa), exponent - 25);
  }
  return sign ? -v : v;
}

TEST(Float16Test, EveryHalfRoundTrips) {
  for (uint32_t h = 0; h < 0x10000u; ++h) {
    const double v = HalfToDouble(uint16_t(h));
    if (std::isnan(v)) continue;
    EXPECT_EQ(FloatToHalf(float(v)), h) << std::hex << h;
  }
}

TEST(Float16Test, MidpointsRoundToEvenAndOthersToNearest) {
  // Positive finite neighbours a < b (b = a + 1 ulp); their midpoint is a float exactly.
  for (uint32_t a = 0; a < 0x7bffu; ++a) {
    const double lo = HalfToDouble(uint16_t(a)), hi = HalfToDouble(uint16_t(a + 1));
    const float mid = float((lo + hi) / 2);
    ASSERT_EQ(double(mid), (lo + hi) / 2);
    const uint32_t even = (a & 1u) ? a + 1 : a;
    EXPECT_EQ(FloatToHalf(mid), even) << std::hex << a;
    EXPECT_EQ(FloatToHalf(-mid), even | 0x8000u) << std::hex << a;
    EXPECT_EQ(FloatToHalf(std::nextafter(mid, 0.0f)), a) << std::hex << a;
    EXPECT_EQ(FloatToHalf(std::nextafter(mid, HUGE_VALF)), a + 1) << std::hex << a;
  }
}

TEST(Float16Test, Edges) {
  EXPECT_EQ(FloatToHalf(65504.0f), 0x7bffu);
  EXPECT_EQ(FloatToHalf(65519.99f), 0x7bffu);
  EXPECT_EQ(FloatToHalf(65520.0f), 0x7c00u);  // the midpoint to 2^16 rounds to even: infinity
  EXPECT_EQ(FloatToHalf(1e10f), 0x7c00u);
  EXPECT_EQ(FloatToHalf(-HUGE_VALF), 0xfc00u);
  EXPECT_EQ(FloatToHalf(std::ldexp(1.0f, -25)), 0u);  // half of the smallest subnormal: even
  EXPECT_EQ(FloatToHalf(std::ldexp(1.0f, -26)), 0u);
  EXPECT_EQ(FloatToHalf(-0.0f), 0x8000u);
  EXPECT_EQ(FloatToHalf(std::numeric_limits<float>::quiet_NaN()) & 0x7e00u, 0x7e00u);
}

}  // namespace
}  // namespace ness::io
