// SPDX-License-Identifier: MIT
// Device buffer round trips at odd sizes (including 0 and 1), views, fills, range errors, and
// KernelTimer collecting profiled time.
#include "host/buffer.hpp"

#include <gtest/gtest.h>

#include "ness/error.hpp"

#include "host/launch/launch_util.hpp"
#include "tests/test_util.hpp"

namespace ness::host {

class BufferRoundTrip : public ::testing::TestWithParam<size_t> {};

TEST_P(BufferRoundTrip, FloatsAndBytesComeBackExactly) {
  auto& rt = test::TestRuntime();
  auto rng = test::TestRng();
  const size_t n = GetParam();
  const auto values = test::RandomFloats(n, rng);
  DeviceBuffer<float> buffer(rt.context(), n);
  EXPECT_EQ(buffer.size(), n);
  EXPECT_EQ(buffer.bytes(), n * sizeof(float));
  buffer.Write(rt.queue(), values);
  EXPECT_EQ(buffer.ToHost(rt.queue()), values);

  std::vector<unsigned char> bytes(n);
  for (size_t i = 0; i < n; ++i) bytes[i] = static_cast<unsigned char>(rng());
  DeviceBuffer<unsigned char> byte_buffer(rt.context(), n);
  byte_buffer.Write(rt.queue(), bytes);
  EXPECT_EQ(byte_buffer.ToHost(rt.queue()), bytes);
}

INSTANTIATE_TEST_SUITE_P(OddSizes,
                         BufferRoundTrip,
                         ::testing::Values(0, 1, 3, 17, 1023, 4097, 1000003));

TEST(Buffer, ViewsReadAndWriteTheirRangeOnly) {
  auto& rt = test::TestRuntime();
  DeviceBuffer<int> buffer(rt.context(), 11);
  buffer.Fill(rt.queue(), -1);
  auto view = buffer.View(3, 5);
  view.Write(rt.queue(), {1, 2, 3, 4, 5});
  EXPECT_EQ(view.ToHost(rt.queue()), (std::vector<int>{1, 2, 3, 4, 5}));
  EXPECT_EQ(buffer.ToHost(rt.queue()), (std::vector<int>{-1, -1, -1, 1, 2, 3, 4, 5, -1, -1, -1}));
  EXPECT_THROW(buffer.View(8, 4), InvalidArgument);
  EXPECT_THROW(view.Write(rt.queue(), std::vector<int>(6)), InvalidArgument);
  std::vector<int> too_many(12);
  EXPECT_THROW(buffer.Write(rt.queue(), too_many.data(), too_many.size()), InvalidArgument);
}

TEST(Buffer, KernelTimerSumsLaunchesPerKernel) {
  auto& rt = test::TestRuntime();
  const int n = 4097;
  DeviceBuffer<float> x(rt.context(), n);
  DeviceBuffer<float> y(rt.context(), n);
  x.Fill(rt.queue(), 1.0f);
  cl::Kernel kernel = rt.GetKernel("common/selfcheck.cl", "selfcheck_axpb");
  SetArgs(kernel, x, y, 2.0f, 0.5f, n);
  KernelTimer timer;
  Launch(rt.queue(), kernel, cl::NDRange(RoundUp(n, 64)), cl::NDRange(64), &timer);
  Launch(rt.queue(), kernel, cl::NDRange(RoundUp(n, 64)), cl::NDRange(64), &timer);
  const auto times = timer.Collect();
  ASSERT_EQ(times.count("selfcheck_axpb"), 1u);
  EXPECT_GE(times.at("selfcheck_axpb"), 0.0);
  EXPECT_NE(timer.Report().find("selfcheck_axpb"), std::string::npos);
  for (float v : y.ToHost(rt.queue())) ASSERT_FLOAT_EQ(v, 2.5f);
}

TEST(Buffer, LaunchErrorNamesTheKernel) {
  auto& rt = test::TestRuntime();
  DeviceBuffer<float> x(rt.context(), 10);
  cl::Kernel kernel = rt.GetKernel("common/selfcheck.cl", "selfcheck_axpb");
  SetArgs(kernel, x, x, 1.0f, 0.0f, 10);
  try {
    // A global size not divisible by the local size is invalid in OpenCL 1.2.
    Launch(rt.queue(), kernel, cl::NDRange(10), cl::NDRange(3));
    FAIL() << "no exception";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("[selfcheck_axpb]"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("clEnqueueNDRangeKernel"), std::string::npos);
  }
}

}  // namespace ness::host
