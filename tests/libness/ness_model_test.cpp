// SPDX-License-Identifier: MIT
// The public NeSS API: NessModel maps against the double U-Net reference (BGR -> RGB, [0, 1]
// scaling, zero padding to a multiple of 16 on the right/bottom and crop back), input formats,
// load errors, and the NeSS-ST detector (Shi-Tomasi candidates re-ranked by exp(-NeSS)).
#include "ness/ness_model.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ness/detector.hpp"
#include "ness/error.hpp"

#include "host/nn/safetensors.hpp"
#include "libness/src/ness_model_internal.hpp"
#include "tests/host/nn/unet_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

using host::nn::UNetArch;
using reference::Nchw;

// A 5-level (size multiple 16) narrow model with random weights, saved to a scratch file.
std::string SaveModel(const std::string& name, UNetArch* arch_out = nullptr) {
  const UNetArch arch = UNetArch::Scaled(4);
  if (arch_out) *arch_out = arch;
  const std::string path = (test::ScratchDir() / name).string();
  host::nn::WriteSafetensors(path, test::RandomUNetWeights(arch, test::TestSeed(), 2.0f));
  return path;
}

// The reference map of a BGR CV_8UC3 image zero-padded to ph x pw, cropped back.
cv::Mat ReferenceMap(const std::string& path, const cv::Mat& bgr, int ph, int pw) {
  host::nn::TensorFile w = host::nn::ReadSafetensors(path);
  const UNetArch arch = host::nn::InferArch(&w, path);
  reference::UNetReference ref(arch, w);
  Nchw x(1, 3, ph, pw);
  for (int y = 0; y < bgr.rows; ++y)
    for (int xx = 0; xx < bgr.cols; ++xx) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, xx);
      for (int c = 0; c < 3; ++c) x.at(0, c, y, xx) = double(float(p[2 - c] * (1.0 / 255)));
    }
  const Nchw out = ref.Forward(x, false);
  cv::Mat map(bgr.rows, bgr.cols, CV_32FC1);
  for (int y = 0; y < bgr.rows; ++y)
    for (int xx = 0; xx < bgr.cols; ++xx) map.at<float>(y, xx) = float(out.at(0, 0, y, xx));
  return map;
}

cv::Mat RandomBgr(int rows, int cols, uint32_t seed) {
  cv::Mat m(rows, cols, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

double MapError(const cv::Mat& a, const cv::Mat& b) {
  return cv::norm(a, b, cv::NORM_L2) / std::max(cv::norm(b, cv::NORM_L2), 1e-30);
}

TEST(NessModelTest, MapMatchesReferenceInRgb) {
  const std::string path = SaveModel("m.safetensors");
  auto model = NessModel::Load(path);
  EXPECT_EQ(model->architecture(), "down 4,8,16,16,16 up 16,16,16,1 in 3");
  const cv::Mat bgr = RandomBgr(32, 48, test::TestSeed());
  const cv::Mat map = model->ComputeMap(bgr);
  ASSERT_EQ(map.type(), CV_32FC1);
  ASSERT_EQ(map.size(), bgr.size());
  const cv::Mat want = ReferenceMap(path, bgr, 32, 48);
  EXPECT_LE(MapError(map, want), 1e-5);
  // The channel order matters: the map of the RGB-swapped image is different.
  cv::Mat swapped;
  cv::cvtColor(bgr, swapped, cv::COLOR_BGR2RGB);
  EXPECT_GT(MapError(model->ComputeMap(swapped), want), 1e-3);
  double lo, hi;
  cv::minMaxLoc(map, &lo, &hi);
  EXPECT_GE(lo, 0.0);
  EXPECT_LE(hi, 32.0);
}

TEST(NessModelTest, AnySizeIsZeroPaddedRightBottomAndCropped) {
  const std::string path = SaveModel("m.safetensors");
  auto model = NessModel::Load(path);
  for (auto [rows, cols] : {std::pair{29, 37}, std::pair{1, 1}, std::pair{17, 16}}) {
    const cv::Mat bgr = RandomBgr(rows, cols, test::TestSeed() + rows);
    const cv::Mat map = model->ComputeMap(bgr);
    ASSERT_EQ(map.size(), bgr.size());
    const int ph = (rows + 15) / 16 * 16, pw = (cols + 15) / 16 * 16;
    EXPECT_LE(MapError(map, ReferenceMap(path, bgr, ph, pw)), 1e-5) << rows << "x" << cols;
  }
}

// Large images are computed in tiles whose halo covers the receptive field
// (docs/reliability.md, section Memory of NeSS-ST): the map is the untiled one within float
// rounding (the kernels' summation order depends on the tensor width; 2.4e-7 seen, one ulp of
// values near 2, where a halo short of the receptive field changes values by far more), and the
// device holds a tile's activations instead of the image's.
TEST(NessModelTest, TiledMapEqualsTheUntiledMap) {
  const std::string path = SaveModel("m.safetensors");
  auto whole = NessModel::Load(path);
  auto tiled = NessModel::Load(path);
  host::nn::TensorFile file = host::nn::ReadSafetensors(path);
  EXPECT_EQ(internal::NessTileHalo(host::nn::InferArch(&file, path)), 128);
  internal::SetNessTileInterior(tiled.get(), 112);  // tiles of up to 112 + 2 * 128 pixels
  for (auto [rows, cols] : {std::pair{400, 420}, std::pair{50, 700}, std::pair{371, 385}}) {
    const cv::Mat bgr = RandomBgr(rows, cols, test::TestSeed() + rows);
    const cv::Mat a = whole->ComputeMap(bgr);
    const cv::Mat b = tiled->ComputeMap(bgr);
    ASSERT_EQ(b.size(), bgr.size());
    EXPECT_GT(cv::norm(a, cv::NORM_INF), 0.0);
    EXPECT_LE(cv::norm(a, b, cv::NORM_INF), 1e-5) << rows << "x" << cols;
  }
  EXPECT_LT(tiled->peak_device_bytes(), whole->peak_device_bytes());
  EXPECT_THROW(internal::SetNessTileInterior(tiled.get(), 24), InvalidArgument);
}

TEST(NessModelTest, InputFormatsAgree) {
  const std::string path = SaveModel("m.safetensors");
  auto model = NessModel::Load(path);
  cv::Mat grey(32, 32, CV_8UC1);
  cv::RNG(test::TestSeed()).fill(grey, cv::RNG::UNIFORM, 0, 256);
  cv::Mat bgr, bgra, f32, u16;
  cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  cv::cvtColor(bgr, bgra, cv::COLOR_BGR2BGRA);
  bgr.convertTo(f32, CV_32FC3, 1.0 / 255);
  bgr.convertTo(u16, CV_16UC3, 257.0);  // 255 * 257 = 65535: the same [0, 1] values
  const cv::Mat want = model->ComputeMap(bgr);
  EXPECT_LE(MapError(model->ComputeMap(grey), want), 1e-6);
  EXPECT_LE(MapError(model->ComputeMap(bgra), want), 1e-6);
  EXPECT_LE(MapError(model->ComputeMap(f32), want), 1e-6);
  EXPECT_LE(MapError(model->ComputeMap(u16), want), 1e-6);
  EXPECT_THROW(model->ComputeMap(cv::Mat()), InvalidArgument);
  EXPECT_THROW(model->ComputeMap(cv::Mat(4, 4, CV_8UC2)), InvalidArgument);
  EXPECT_THROW(model->ComputeMap(cv::Mat(4, 4, CV_64FC1)), InvalidArgument);
}

TEST(NessModelTest, TrainingCheckpointLoadsAsTheSameModel) {
  const std::string path = SaveModel("m.safetensors");
  host::nn::TensorFile f = host::nn::ReadSafetensors(path);
  f.tensors["train.adam.m.unet.down_layers.0.0.0.bias"] = host::nn::HostTensor::F32({4});
  f.tensors["train.iteration"] = host::nn::HostTensor::I64({}, {7});
  const std::string ckpt = (std::filesystem::path(path).parent_path() / "c.safetensors").string();
  host::nn::WriteSafetensors(ckpt, f);
  const cv::Mat bgr = RandomBgr(32, 48, test::TestSeed());
  const cv::Mat want = NessModel::Load(path)->ComputeMap(bgr);
  const cv::Mat got = NessModel::Load(ckpt)->ComputeMap(bgr);
  EXPECT_EQ(cv::norm(got, want, cv::NORM_INF), 0.0);
  // Other stray tensors are still refused.
  f.tensors["extra.weight"] = host::nn::HostTensor::F32({4});
  host::nn::WriteSafetensors(ckpt, f);
  EXPECT_THROW(NessModel::Load(ckpt), IoError);
}

TEST(NessModelTest, LoadErrorsNameTheFile) {
  const std::string missing = (test::ScratchDir() / "missing.safetensors").string();
  try {
    NessModel::Load(missing);
    FAIL();
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr(missing));
  }
  const std::string wrong = (test::ScratchDir() / "wrong.safetensors").string();
  host::nn::TensorFile f;
  f.tensors["unet.down_layers.0.0.0.weight"] = host::nn::HostTensor::F32({4, 3, 3, 3});
  host::nn::WriteSafetensors(wrong, f);
  try {
    NessModel::Load(wrong);
    FAIL();
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr(wrong));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("U-Net weights"));
  }
  DetectorOptions o;
  o.kind = DetectorKind::kNessSt;
  std::string error;
  EXPECT_FALSE(o.Check(&error));
  EXPECT_THAT(error, ::testing::HasSubstr("model_path"));
  EXPECT_THROW(Detector::Create(o), InvalidArgument);
  o.model_path = missing;
  EXPECT_THROW(Detector::Create(o), IoError);
}

// The IoError message of NessModel::Load, or "" when it loads.
std::string LoadModelError(const std::string& path) {
  try {
    NessModel::Load(path);
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}

TEST(NessModelTest, ModelsThatCannotGiveANessMapAreRefusedAtLoad) {
  // Non-finite weights: every map would be NaN.
  for (const float bad : {std::nanf(""), INFINITY}) {
    host::nn::TensorFile w = test::RandomUNetWeights(UNetArch::Scaled(4), test::TestSeed());
    w.tensors.at("unet.down_layers.2.3.0.weight").f32[5] = bad;
    const std::string path = (test::ScratchDir() / "nan.safetensors").string();
    host::nn::WriteSafetensors(path, w);
    EXPECT_THAT(LoadModelError(path),
                ::testing::HasSubstr(path + "': tensor 'unet.down_layers.2.3.0.weight' holds " +
                                     (std::isnan(bad) ? "NaN" : "inf") + " (at index 5"));
  }
  // Output channels other than 1 (the NeSS map), input channels other than 3 (RGB).
  for (const int out : {2, 16}) {
    UNetArch arch = UNetArch::Scaled(4);
    arch.up_channels.back() = out;
    const std::string path = (test::ScratchDir() / "out.safetensors").string();
    host::nn::WriteSafetensors(path, test::RandomUNetWeights(arch, test::TestSeed()));
    EXPECT_THAT(LoadModelError(path),
                ::testing::HasSubstr("tensor 'unet.up_layers.3.conv.1.0.weight' gives " +
                                     std::to_string(out) + " output channels"));
  }
  for (const int in : {1, 4}) {
    UNetArch arch = UNetArch::Scaled(4);
    arch.in_channels = in;
    const std::string path = (test::ScratchDir() / "in.safetensors").string();
    host::nn::WriteSafetensors(path, test::RandomUNetWeights(arch, test::TestSeed()));
    EXPECT_THAT(LoadModelError(path),
                ::testing::HasSubstr("tensor 'unet.down_layers.0.0.0.weight' takes " +
                                     std::to_string(in) + " input channels"));
  }
  EXPECT_EQ(LoadModelError(SaveModel("good.safetensors")), "");
}

TEST(NessStDetectorTest, RanksShiTomasiCandidatesByExpMinusNess) {
  const std::string path = SaveModel("m.safetensors");
  const cv::Mat full = cv::imread(test::SourceDir() + "/data/images/building.jpg");
  ASSERT_FALSE(full.empty());
  const cv::Mat image = full(cv::Rect(100, 80, 75, 61)).clone();  // not a multiple of 16
  DetectorOptions st;
  st.num_keypoints = 1 << 20;  // every candidate
  st.subpixel = false;
  const Detection all = Detector::Create(st)->Detect(image);
  ASSERT_GT(all.keypoints.size(), 45u);
  const cv::Mat ness = NessModel::Load(path)->ComputeMap(image);
  struct Expected {
    float score, s;
    int x, y;
  };
  std::vector<Expected> want;
  for (const auto& k : all.keypoints) {
    const int x = int(k.x), y = int(k.y);
    want.push_back({std::exp(-ness.at<float>(y, x)), k.base_score, x, y});
  }
  std::stable_sort(want.begin(), want.end(), [&](const Expected& a, const Expected& b) {
    if (a.score != b.score) return a.score > b.score;
    return a.y != b.y ? a.y < b.y : a.x < b.x;
  });
  DetectorOptions o = st;
  o.kind = DetectorKind::kNessSt;
  o.model_path = path;
  o.num_keypoints = 30;
  const Detection got = Detector::Create(o)->Detect(image);
  ASSERT_EQ(got.keypoints.size(), 30u);
  for (size_t i = 0; i < 30; ++i) {
    const Keypoint& k = got.keypoints[i];
    EXPECT_EQ(k.x, want[i].x + 0.5f) << i;
    EXPECT_EQ(k.y, want[i].y + 0.5f) << i;
    EXPECT_FLOAT_EQ(k.score, want[i].score) << i;
    EXPECT_FLOAT_EQ(k.ness, -std::log(want[i].score)) << i;
    EXPECT_EQ(k.base_score, want[i].s) << i;
  }
  // More keypoints than candidates: exactly the candidates, never padded.
  o.num_keypoints = 1 << 20;
  EXPECT_EQ(Detector::Create(o)->Detect(image).keypoints.size(), all.keypoints.size());
  // With the sub-pixel step the offsets stay within half a pixel (clamp policy).
  o.subpixel = true;
  o.num_keypoints = 30;
  const Detection sub = Detector::Create(o)->Detect(image);
  for (size_t i = 0; i < sub.keypoints.size(); ++i) {
    EXPECT_LE(std::abs(sub.keypoints[i].x - got.keypoints[i].x), 0.5f);
    EXPECT_LE(std::abs(sub.keypoints[i].y - got.keypoints[i].y), 0.5f);
  }
}

// ness_saliency_threshold: candidates with S above it first (by exp(-NeSS)), then the others
// in the same order; k still comes back. Compared with an order rebuilt here from the Shi-Tomasi
// candidates and the NeSS map.
TEST(NessStDetectorTest, SalientCandidatesFirstThenTheRest) {
  const std::string path = SaveModel("m.safetensors");
  const cv::Mat full = cv::imread(test::SourceDir() + "/data/images/building.jpg");
  ASSERT_FALSE(full.empty());
  const cv::Mat image = full(cv::Rect(100, 80, 75, 61)).clone();
  DetectorOptions st;
  st.num_keypoints = 1 << 20;
  st.subpixel = false;
  const Detection all = Detector::Create(st)->Detect(image);
  std::vector<float> s;
  for (const auto& k : all.keypoints) s.push_back(k.base_score);
  std::sort(s.begin(), s.end());
  const float threshold = s[s.size() / 2];  // half the candidates are salient
  const cv::Mat ness = NessModel::Load(path)->ComputeMap(image);
  struct Expected {
    int tier;
    float score;
    int x, y;
  };
  std::vector<Expected> want;
  for (const auto& k : all.keypoints) {
    const int x = int(k.x), y = int(k.y);
    want.push_back({k.base_score > threshold ? 0 : 1, std::exp(-ness.at<float>(y, x)), x, y});
  }
  std::stable_sort(want.begin(), want.end(), [&](const Expected& a, const Expected& b) {
    if (a.tier != b.tier) return a.tier < b.tier;
    if (a.score != b.score) return a.score > b.score;
    return a.y != b.y ? a.y < b.y : a.x < b.x;
  });
  DetectorOptions o = st;
  o.kind = DetectorKind::kNessSt;
  o.model_path = path;
  o.ness_saliency_threshold = threshold;
  const size_t k = all.keypoints.size() * 3 / 4;  // more than the salient half: both groups
  o.num_keypoints = static_cast<int>(k);
  auto det = Detector::Create(o);
  const Detection got = det->Detect(image);
  ASSERT_EQ(got.keypoints.size(), k);
  EXPECT_EQ(det->last_timings().num_salient,
            std::count_if(want.begin(), want.end(), [](const Expected& e) { return e.tier == 0; }));
  for (size_t i = 0; i < k; ++i) {
    EXPECT_EQ(got.keypoints[i].x, want[i].x + 0.5f) << i;
    EXPECT_EQ(got.keypoints[i].y, want[i].y + 0.5f) << i;
  }
  o.ness_saliency_threshold = -1;
  EXPECT_THROW(Detector::Create(o), InvalidArgument);
}

TEST(NessStDetectorTest, KeepMapsReturnsTheNessMap) {
  const std::string path = SaveModel("m.safetensors");
  const cv::Mat image = RandomBgr(37, 29, test::TestSeed());
  DetectorOptions o;
  o.kind = DetectorKind::kNessSt;
  o.model_path = path;
  DetectOptions keep;
  keep.keep_maps = true;
  const Detection d = Detector::Create(o)->Detect(image, keep);
  ASSERT_EQ(d.ness_map.rows, image.rows);
  ASSERT_EQ(d.ness_map.cols, image.cols);
  ASSERT_EQ(d.ness_map.type(), CV_32FC1);
  EXPECT_EQ(cv::norm(d.ness_map, NessModel::Load(path)->ComputeMap(image), cv::NORM_INF), 0.0);
  EXPECT_FALSE(d.score_map.empty());
  EXPECT_TRUE(Detector::Create(o)->Detect(image).ness_map.empty()) << "only with keep_maps";
}

}  // namespace
}  // namespace ness
