// SPDX-License-Identifier: MIT
// Detector kernels (kernels/detector/ via host/launch/shi_tomasi) against the naive double
// references of tests/reference/detector_reference: grey conversion for every input type, the
// four score maps, NMS, top-k and the Newton offsets, on random images of edge sizes, with guard
// bands after every device buffer and sentinels in the score halo.
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <set>
#include <tuple>

#include "host/launch/shi_tomasi.hpp"
#include "libness/src/base_detector.hpp"
#include "tests/detector/detector_test_util.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

using host::Candidate;
using host::ShiTomasiConfig;
using host::ShiTomasiPipeline;

struct Size {
  int w, h;
};
// 1x1, 2x2, 5x5 (smaller than the NMS window), odd, not multiples of the 16-column vector or
// the 32-row tile, exactly one tile, and degenerate strips.
const Size kSizes[] = {{1, 1},
                       {2, 2},
                       {5, 5},
                       {3, 7},
                       {17, 13},
                       {16, 32},
                       {33, 65},
                       {97, 41},
                       {1, 40},
                       {40, 1},
                       {1, 4000},
                       {4000, 1}};

uint32_t Bits(float f) {
  uint32_t b;
  std::memcpy(&b, &f, 4);
  return b;
}

// score_rows 0: the device's default (1024 rows per work-item on a CPU); 7 puts many work-item
// boundaries inside every test image.
std::unique_ptr<ShiTomasiPipeline> MakePipeline(DetectorKind kind,
                                                int nms_size = 5,
                                                int score_rows = 0) {
  ShiTomasiConfig config;
  config.kind = internal::BaseScoreOf(kind);
  config.nms_size = nms_size;
  config.score_rows = score_rows;
  config.guard = 64;
  return std::make_unique<ShiTomasiPipeline>(test::DetectorRuntime(), config);
}

void ExpectGuardIntact(const std::vector<float>& buffer, size_t from, const char* what) {
  size_t bad = 0;
  for (size_t i = from; i < buffer.size(); ++i) bad += Bits(buffer[i]) != host::kGuardBits;
  EXPECT_EQ(bad, 0u) << what << ": guard band overwritten";
  EXPECT_EQ(buffer.size() - from, 64u);
}

class GreyTest : public ::testing::TestWithParam<std::tuple<int, int>> {};

TEST_P(GreyTest, MatchesReferenceAndPadsWithZeros) {
  const int depth = std::get<0>(GetParam());
  const int channels = std::get<1>(GetParam());
  auto rng = test::TestRng();
  auto pipeline = MakePipeline(DetectorKind::kShiTomasi);
  for (Size s : {Size{1, 1}, Size{19, 7}, Size{33, 3}}) {
    const cv::Mat image = test::RandomImage(s.w, s.h, CV_MAKETYPE(depth, channels), rng);
    pipeline->ComputeMaps(image);
    const auto ref = reference::Grey(image);
    const auto diff = test::Compare(pipeline->GreyToHost(), ref);
    EXPECT_LT(diff.max_abs, 1e-6) << test::SizeName(s.w, s.h);
    // Whole padded buffer: zeros outside the image, the guard after it intact.
    const auto padded = pipeline->PaddedGreyToHost();
    const auto& layout = pipeline->grey_layout();
    size_t nonzero_outside = 0;
    for (int y = -layout.pad; y < layout.height + layout.pad; ++y)
      for (int x = -layout.pad; x < layout.pitch - layout.pad; ++x) {
        const bool inside = x >= 0 && y >= 0 && x < s.w && y < s.h;
        if (!inside) nonzero_outside += padded[layout.Index(x, y)] != 0.0f;
      }
    EXPECT_EQ(nonzero_outside, 0u) << test::SizeName(s.w, s.h);
    ExpectGuardIntact(padded, layout.size(), "grey");
  }
}

INSTANTIATE_TEST_SUITE_P(AllInputTypes,
                         GreyTest,
                         ::testing::Combine(::testing::Values(CV_8U, CV_16U, CV_32F),
                                            ::testing::Values(1, 3, 4)));

class ScoreTest : public ::testing::TestWithParam<DetectorKind> {};

TEST_P(ScoreTest, MatchesReferenceOnEdgeSizes) {
  auto rng = test::TestRng();
  for (int rows : {0, 7}) {
    auto pipeline = MakePipeline(GetParam(), 5, rows);
    for (Size s : kSizes) {
      const cv::Mat image = test::RandomImage(s.w, s.h, CV_8UC3, rng);
      pipeline->ComputeMaps(image);  // allocates for this size
      // Sentinel everywhere, then recompute: the kernel must write exactly its region.
      pipeline->FillScoreBits(host::kGuardBits);
      pipeline->ComputeMaps(image);
      // Reference from the device's grey (grey is tested on its own above).
      const auto grey = reference::FromMat(pipeline->GreyToHost());
      const auto ref = reference::Score(grey, GetParam());
      const cv::Mat score = pipeline->ScoreToHost();
      const auto diff = test::Compare(score, ref);
      // fp32 with the order of a separable filter vs direct double sums: relative to the map's
      // scale (cf. OpenCV's CornerMinEigenVal test, 1e-5 relative).
      EXPECT_LE(diff.max_abs, 2e-6 * diff.max_ref + 1e-9)
          << test::SizeName(s.w, s.h) << " max_ref " << diff.max_ref;
      EXPECT_LE(diff.rel_l2, 1e-5) << test::SizeName(s.w, s.h);

      const auto padded = pipeline->PaddedScoreToHost();
      const auto& layout = pipeline->score_layout();
      const int written_cols = static_cast<int>(host::RoundUp(s.w, 16));
      size_t bad = 0;
      for (int y = -layout.pad; y < layout.height + layout.pad; ++y)
        for (int x = -layout.pad; x < layout.pitch - layout.pad; ++x) {
          const uint32_t b = Bits(padded[layout.Index(x, y)]);
          const bool written = y >= 0 && y < s.h && x >= 0 && x < written_cols;
          if (!written) {
            bad += b != host::kGuardBits;
          } else if (x >= s.w) {
            bad += padded[layout.Index(x, y)] != -std::numeric_limits<float>::infinity();
          } else {
            bad += b == host::kGuardBits;
          }
        }
      EXPECT_EQ(bad, 0u) << test::SizeName(s.w, s.h) << " rows " << rows
                         << ": writes outside the score region";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllKinds,
                         ScoreTest,
                         ::testing::Values(DetectorKind::kShiTomasi,
                                           DetectorKind::kHarris,
                                           DetectorKind::kDoH,
                                           DetectorKind::kLoG),
                         [](const auto& info) {
                           std::string n = ToString(info.param);
                           for (auto& c : n)
                             if (c == '-') c = '_';
                           return n;
                         });

// NMS, top-k and sub-pixel offsets on the device's own score map (so that they are tested in
// isolation from fp32 rounding of the map).
class SelectionTest : public ::testing::TestWithParam<int> {};

void CheckSelection(
    ShiTomasiPipeline& pipeline, int border, float threshold, int k, const std::string& name) {
  const auto score = reference::FromMat(pipeline.ScoreToHost());
  const int radius = pipeline.config().nms_size / 2;
  const auto ref_all = reference::TopK(reference::Nms(score, radius, border, threshold), -1);
  const auto dev_all = pipeline.Candidates(border, threshold);
  ASSERT_EQ(dev_all.size(), ref_all.size()) << name;
  for (size_t i = 0; i < ref_all.size(); ++i) {
    ASSERT_EQ(dev_all[i].x, ref_all[i].x) << name << " candidate " << i;
    ASSERT_EQ(dev_all[i].y, ref_all[i].y) << name << " candidate " << i;
    ASSERT_EQ(dev_all[i].score, static_cast<float>(ref_all[i].score)) << name;
    const auto off = reference::SubpixelOffset(score, ref_all[i].x, ref_all[i].y);
    const double tol = 1e-4 * (1.0 + std::abs(off.x) + std::abs(off.y));
    EXPECT_NEAR(dev_all[i].dx, off.x, tol) << name << " candidate " << i;
    EXPECT_NEAR(dev_all[i].dy, off.y, tol) << name << " candidate " << i;
  }
  const auto dev_k = pipeline.TopK(k, border, threshold);
  const auto ref_k = reference::TopK(ref_all, k);
  ASSERT_EQ(dev_k.size(), ref_k.size()) << name;
  for (size_t i = 0; i < ref_k.size(); ++i) {
    EXPECT_EQ(dev_k[i].x, ref_k[i].x) << name;
    EXPECT_EQ(dev_k[i].y, ref_k[i].y) << name;
  }
  // Guard after the candidate capacity.
  const auto records = pipeline.CandidateBufferToHost();
  size_t bad = 0;
  for (size_t i = records.size() - 64; i < records.size(); ++i)
    bad += records[i].score_bits != host::kGuardBits || records[i].index != host::kGuardBits;
  EXPECT_EQ(bad, 0u) << name << ": candidate guard overwritten";
}

TEST_P(SelectionTest, MatchesReferenceOnRandomImages) {
  const int nms_size = GetParam();
  auto rng = test::TestRng();
  for (int rows : {0, 7}) {
    auto pipeline = MakePipeline(DetectorKind::kShiTomasi, nms_size, rows);
    for (Size s : kSizes) {
      const cv::Mat image = test::RandomImage(s.w, s.h, CV_8UC3, rng);
      pipeline->ComputeMaps(image);
      for (int border : {0, 2}) {
        CheckSelection(*pipeline,
                       border,
                       0.0f,
                       7,
                       test::SizeName(s.w, s.h) + " rows " + std::to_string(rows) + " border " +
                           std::to_string(border));
      }
      CheckSelection(*pipeline, 2, 0.02f, 1000000, test::SizeName(s.w, s.h) + " threshold");
    }
  }
}

INSTANTIATE_TEST_SUITE_P(NmsSizes, SelectionTest, ::testing::Values(1, 3, 5, 7));

// Plateaus and exact ties: a few isolated dots on black and a periodic pattern make many equal
// scores, inside one NMS window and across the image.
TEST(SelectionTies, FirstInRasterOrderSurvivesAndTopKIsDeterministic) {
  auto pipeline = MakePipeline(DetectorKind::kShiTomasi, 5);
  cv::Mat image(61, 77, CV_8UC1, cv::Scalar(0));
  for (int y = 6; y < 61; y += 12)
    for (int x = 5; x < 77; x += 9) image.at<uint8_t>(y, x) = 255;
  for (int x = 30; x < 40; ++x) image.at<uint8_t>(3, x) = 128;  // a line: plateau of equal S
  pipeline->ComputeMaps(image);
  CheckSelection(*pipeline, 2, 0.0f, 13, "dots");
  const auto a = pipeline->TopK(13, 2, 0.0f);
  const auto b = pipeline->TopK(13, 2, 0.0f);
  ASSERT_EQ(a.size(), 13u);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(a[i].x == b[i].x && a[i].y == b[i].y);
  // 2x2-cell checkerboard: shifting by 2 pixels inverts it, which leaves S bit-identical, so the
  // interior is made of exact ties at distance 2 (inside one 5x5 window).
  cv::Mat board(37, 45, CV_8UC3);
  for (int y = 0; y < board.rows; ++y)
    for (int x = 0; x < board.cols; ++x)
      board.at<cv::Vec3b>(y, x) =
          ((x / 2 + y / 2) % 2) ? cv::Vec3b(255, 255, 255) : cv::Vec3b(0, 0, 0);
  pipeline->ComputeMaps(board);
  const cv::Mat s = pipeline->ScoreToHost();
  ASSERT_GT(s.at<float>(20, 20), 0.0f);
  ASSERT_EQ(s.at<float>(20, 20), s.at<float>(22, 20));
  ASSERT_EQ(s.at<float>(20, 20), s.at<float>(20, 24));
  CheckSelection(*pipeline, 2, 0.0f, 50, "checkerboard");
}

TEST(SelectionTopK, NeverPadsAndReturnsExactlyK) {
  auto pipeline = MakePipeline(DetectorKind::kShiTomasi, 5);
  cv::Mat flat(40, 50, CV_8UC3, cv::Scalar(100, 100, 100));
  pipeline->ComputeMaps(flat);
  // A constant image has S = 0 away from the image edge; border 3 keeps only the flat interior.
  EXPECT_TRUE(pipeline->TopK(10, 3, 0.0f).empty());
  auto rng = test::TestRng();
  pipeline->ComputeMaps(test::RandomImage(50, 40, CV_8UC3, rng));
  const auto all = pipeline->Candidates(2, 0.0f);
  ASSERT_GT(all.size(), 20u);
  EXPECT_EQ(pipeline->TopK(20, 2, 0.0f).size(), 20u);
  EXPECT_EQ(pipeline->TopK(static_cast<int>(all.size()) + 5, 2, 0.0f).size(), all.size());
}

TEST(SelectTopK, OrdersByScoreThenRasterIndex) {
  std::vector<host::CandidateRecord> r;
  auto add = [&r](float s, uint32_t i) { r.push_back({Bits(s), i, 0, 0}); };
  add(1.0f, 9);
  add(2.0f, 5);
  add(1.0f, 3);
  add(2.0f, 4);
  add(0.5f, 0);
  auto k3 = r;
  host::SelectTopK(&k3, 3);
  ASSERT_EQ(k3.size(), 3u);
  EXPECT_EQ(k3[0].index, 4u);
  EXPECT_EQ(k3[1].index, 5u);
  EXPECT_EQ(k3[2].index, 3u);
  auto all = r;
  host::SelectTopK(&all, -1);
  ASSERT_EQ(all.size(), 5u);
  EXPECT_EQ(all[3].index, 9u);
  EXPECT_EQ(all[4].index, 0u);
}

TEST(ShiTomasiCandidates, ReturnsGreyAndSortedCandidates) {
  auto pipeline = MakePipeline(DetectorKind::kShiTomasi, 5);
  auto rng = test::TestRng();
  const cv::Mat image = test::RandomImage(45, 38, CV_8UC3, rng);
  const auto out = host::ComputeShiTomasiCandidates(*pipeline, image, 4, 0.005f);
  EXPECT_EQ(out.grey.cols, 45);
  EXPECT_EQ(out.grey.rows, 38);
  EXPECT_LT(test::Compare(out.grey, reference::Grey(image)).max_abs, 1e-6);
  ASSERT_FALSE(out.candidates.empty());
  for (size_t i = 0; i < out.candidates.size(); ++i) {
    const auto& c = out.candidates[i];
    EXPECT_GT(c.score, 0.005f);
    EXPECT_TRUE(c.x >= 4 && c.y >= 4 && c.x < 41 && c.y < 34);
    if (i > 0) {
      EXPECT_GE(out.candidates[i - 1].score, c.score);
    }
  }
}

}  // namespace
}  // namespace ness
