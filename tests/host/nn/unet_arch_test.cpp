// SPDX-License-Identifier: MIT
// U-Net architecture description: the 84 tensor names and shapes of docs/algorithm.md section 6,
// the parameter count, PyTorch-default initialisation bounds, and weight-file validation errors.
#include "host/nn/unet_arch.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "ness/error.hpp"

namespace ness::host::nn {
namespace {

using ::testing::HasSubstr;

TEST(UNetArchTest, PaperNetworkHasTheAuthorsTensorNames) {
  const auto specs = ParamSpecs(UNetArch::Paper());
  ASSERT_EQ(specs.size(), 84u);
  std::set<std::string> names;
  for (const auto& s : specs) names.insert(s.name);
  EXPECT_EQ(names.size(), 84u);
  // Built independently from the list of docs/algorithm.md section 6.
  std::set<std::string> expected;
  for (const char* p : {"unet.down_layers.0.0.0", "unet.down_layers.0.1.0"})
    for (const char* f : {"weight", "bias"}) expected.insert(std::string(p) + "." + f);
  for (int i = 1; i <= 4; ++i) {
    const std::string p = "unet.down_layers." + std::to_string(i);
    for (const char* f : {"weight", "bias", "running_mean", "running_var", "num_batches_tracked"})
      expected.insert(p + ".0." + f);
    for (const char* c : {".3.0.", ".4.0."})
      for (const char* f : {"weight", "bias"}) expected.insert(p + c + f);
  }
  for (int i = 0; i <= 3; ++i) {
    const std::string p = "unet.up_layers." + std::to_string(i);
    for (const char* f : {"weight", "bias", "running_mean", "running_var", "num_batches_tracked"})
      expected.insert(p + ".up_conv.0." + f);
    for (const char* c : {".up_conv.2.", ".conv.0.0.", ".conv.1.0."})
      for (const char* f : {"weight", "bias"}) expected.insert(p + c + f);
  }
  EXPECT_EQ(names, expected);
}

TEST(UNetArchTest, PaperShapesAndParameterCount) {
  const auto arch = UNetArch::Paper();
  std::map<std::string, std::vector<int64_t>> shape;
  for (const auto& s : ParamSpecs(arch)) shape[s.name] = s.shape;
  EXPECT_EQ(shape["unet.down_layers.0.0.0.weight"], (std::vector<int64_t>{16, 3, 3, 3}));
  EXPECT_EQ(shape["unet.down_layers.1.0.running_var"], (std::vector<int64_t>{16}));
  EXPECT_EQ(shape["unet.down_layers.1.0.num_batches_tracked"], (std::vector<int64_t>{}));
  EXPECT_EQ(shape["unet.down_layers.1.3.0.weight"], (std::vector<int64_t>{32, 16, 3, 3}));
  EXPECT_EQ(shape["unet.down_layers.4.4.0.weight"], (std::vector<int64_t>{64, 64, 3, 3}));
  EXPECT_EQ(shape["unet.up_layers.0.up_conv.2.weight"], (std::vector<int64_t>{64, 64, 2, 2}));
  EXPECT_EQ(shape["unet.up_layers.0.conv.0.0.weight"], (std::vector<int64_t>{128, 128, 3, 3}));
  EXPECT_EQ(shape["unet.up_layers.2.conv.0.0.weight"], (std::vector<int64_t>{96, 96, 3, 3}));
  EXPECT_EQ(shape["unet.up_layers.2.conv.1.0.weight"], (std::vector<int64_t>{64, 96, 3, 3}));
  EXPECT_EQ(shape["unet.up_layers.3.conv.0.0.weight"], (std::vector<int64_t>{80, 80, 3, 3}));
  EXPECT_EQ(shape["unet.up_layers.3.conv.1.0.weight"], (std::vector<int64_t>{1, 80, 3, 3}));
  EXPECT_EQ(shape["unet.up_layers.3.conv.1.0.bias"], (std::vector<int64_t>{1}));
  // Summed by hand from the layer list: about 0.93 M (docs/algorithm.md section 6), 3.54 MiB of
  // float32.
  EXPECT_EQ(TrainableParameterCount(arch), 926001);
  EXPECT_EQ(arch.size_multiple(), 16);
}

TEST(UNetArchTest, ScaledAndInvalidArchitectures) {
  const auto a = UNetArch::Scaled(4);
  EXPECT_EQ(a.down_channels, (std::vector<int>{4, 8, 16, 16, 16}));
  EXPECT_EQ(a.up_channels, (std::vector<int>{16, 16, 16, 1}));
  EXPECT_EQ(ParamSpecs(a).size(), 84u);
  std::string error;
  UNetArch bad;
  bad.up_channels = {64, 1};
  EXPECT_FALSE(bad.Check(&error));
  EXPECT_THAT(error, HasSubstr("up block"));
  EXPECT_THROW(ParamSpecs(bad), InvalidArgument);
  UNetArch two;
  two.down_channels = {4, 8};
  two.up_channels = {1};
  EXPECT_TRUE(two.Check(&error));
  EXPECT_EQ(ParamSpecs(two).size(), 4u + 9u + 11u);
  EXPECT_EQ(two.size_multiple(), 2);
}

TEST(UNetArchTest, InitialisationFollowsPyTorchDefaults) {
  const auto arch = UNetArch::Paper();
  const TensorFile w = InitialWeights(arch, 42);
  ValidateWeights(arch, w, "init");
  for (const auto& s : ParamSpecs(arch)) {
    const HostTensor& t = w.tensors.at(s.name);
    if (s.kind == ParamKind::kBnCount) {
      EXPECT_EQ(t.i64, std::vector<int64_t>{0});
      continue;
    }
    double lo = 1e9, hi = -1e9, sum = 0, sum2 = 0;
    for (float v : t.f32) {
      lo = std::min<double>(lo, v);
      hi = std::max<double>(hi, v);
      sum += v;
      sum2 += double(v) * v;
    }
    const double n = static_cast<double>(t.f32.size());
    switch (s.kind) {
      case ParamKind::kBnWeight:
      case ParamKind::kBnVar:
        EXPECT_EQ(lo, 1.0) << s.name;
        EXPECT_EQ(hi, 1.0) << s.name;
        break;
      case ParamKind::kBnBias:
      case ParamKind::kBnMean:
        EXPECT_EQ(lo, 0.0) << s.name;
        EXPECT_EQ(hi, 0.0) << s.name;
        break;
      default: {
        // fan_in: in*9 for conv, weight.size(1)*4 = out*4 for the transposed conv.
        const int fan_in =
            s.kind == ParamKind::kConvTWeight || s.kind == ParamKind::kConvTBias
                ? static_cast<int>(
                      w.tensors.at(s.name.substr(0, s.name.rfind('.')) + ".weight").shape[1]) *
                      4
                : static_cast<int>(
                      w.tensors.at(s.name.substr(0, s.name.rfind('.')) + ".weight").shape[1]) *
                      9;
        const double bound = 1.0 / std::sqrt(double(fan_in));
        EXPECT_GE(lo, -bound) << s.name;
        EXPECT_LT(hi, bound) << s.name;
        if (n >= 1000) {  // uniform on [-b, b]: mean 0, variance b^2 / 3, extremes near +-b
          EXPECT_NEAR(sum / n, 0.0, 0.1 * bound) << s.name;
          EXPECT_NEAR(sum2 / n, bound * bound / 3, 0.1 * bound * bound / 3) << s.name;
          EXPECT_GT(hi, 0.95 * bound) << s.name;
          EXPECT_LT(lo, -0.95 * bound) << s.name;
        }
      }
    }
  }
  // Seeded: same seed, same values; another seed, other values.
  const TensorFile again = InitialWeights(arch, 42);
  const TensorFile other = InitialWeights(arch, 43);
  const auto& name = "unet.up_layers.1.conv.0.0.weight";
  EXPECT_EQ(w.tensors.at(name).f32, again.tensors.at(name).f32);
  EXPECT_NE(w.tensors.at(name).f32, other.tensors.at(name).f32);
}

TEST(UNetArchTest, ValidationNamesEveryProblem) {
  const auto arch = UNetArch::Scaled(4);
  TensorFile w = InitialWeights(arch, 1);
  w.tensors.erase("unet.up_layers.2.conv.1.0.bias");
  w.tensors["unet.extra"] = HostTensor::F32({1});
  w.tensors["unet.down_layers.2.3.0.weight"] = HostTensor::F32({16, 8, 3, 2});
  w.tensors["unet.down_layers.3.0.num_batches_tracked"] = HostTensor::F32({});
  try {
    ValidateWeights(arch, w, "bad.safetensors");
    FAIL() << "no exception";
  } catch (const IoError& e) {
    const std::string m = e.what();
    EXPECT_THAT(m, HasSubstr("bad.safetensors"));
    EXPECT_THAT(m, HasSubstr("missing tensor 'unet.up_layers.2.conv.1.0.bias'"));
    EXPECT_THAT(m, HasSubstr("unexpected tensor 'unet.extra'"));
    EXPECT_THAT(m, HasSubstr("has shape [16, 8, 3, 2], expected [16, 8, 3, 3]"));
    EXPECT_THAT(m, HasSubstr("num_batches_tracked' has dtype F32, expected I64"));
  }
}

TEST(UNetArchTest, InferArchReadsShapesAndStripsReleasePrefix) {
  UNetArch arch;
  arch.down_channels = {8, 16, 24};
  arch.up_channels = {16, 1};
  TensorFile w = InitialWeights(arch, 3);
  TensorFile prefixed;
  for (const auto& [name, t] : w.tensors) prefixed.tensors["m." + name] = t;
  const UNetArch got = InferArch(&prefixed, "p.safetensors");
  EXPECT_EQ(got.down_channels, arch.down_channels);
  EXPECT_EQ(got.up_channels, arch.up_channels);
  EXPECT_EQ(got.in_channels, 3);
  EXPECT_TRUE(prefixed.tensors.count("unet.down_layers.0.0.0.weight"));
  TensorFile empty;
  EXPECT_THROW(InferArch(&empty, "e"), IoError);
  TensorFile broken = w;
  broken.tensors.erase("unet.up_layers.1.up_conv.0.running_mean");
  EXPECT_THROW(InferArch(&broken, "b"), IoError);
}

}  // namespace
}  // namespace ness::host::nn
