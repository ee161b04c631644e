// SPDX-License-Identifier: MIT
// ness::MatchFeatures on a COLMAP database (libness/src/match/colmap_db_matches.cpp), written
// with the colmap-db FeatureWriter and read back with the SQLite C API: a known answer (image a
// holds image b's descriptors permuted, at the same positions) stored under COLMAP's pair_id with
// the columns in image-id order, the two-view geometry of --verify homography (PLANAR, H = I),
// resume and the option checks.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <cstring>
#include <numeric>
#include <random>

#include "ness/error.hpp"
#include "ness/feature_io.hpp"
#include "ness/match_features.hpp"

#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;
constexpr int64_t kMaxId = 2147483647;

// Row i takes descriptor order[i] of a base set (integers in [0, 255], as OpenCV SIFT) and sits
// at the base keypoint order[i]'s position.
ImageFeatures Synthetic(const std::string& name, const std::vector<int>& order) {
  std::mt19937 rng(test::TestSeed());
  std::uniform_int_distribution<int> u(0, 255);
  const int n = static_cast<int>(order.size());
  cv::Mat base(n, 128, CV_32F);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 128; ++j) base.at<float>(i, j) = static_cast<float>(u(rng));
  }
  ImageFeatures f;
  f.name = name;
  f.width = 400;
  f.height = 300;
  f.descriptors.create(n, 128, CV_32F);
  for (int i = 0; i < n; ++i) {
    base.row(order[i]).copyTo(f.descriptors.row(i));
    Keypoint k;
    k.x = 10.5f + 31.0f * static_cast<float>(order[i] % 11);
    k.y = 12.5f + 27.0f * static_cast<float>(order[i] / 11);
    f.keypoints.push_back(k);
  }
  f.descriptor_kind = "sift";
  return f;
}

struct Row {
  int64_t pair_id = 0, rows = 0, cols = 0, config = -1;
  std::vector<uint32_t> data;
  std::vector<double> h;
};

std::vector<Row> Rows(const std::string& db, const std::string& sql) {
  sqlite3* c = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &c, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(c, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sqlite3_errmsg(c);
  std::vector<Row> rows;
  while (s && sqlite3_step(s) == SQLITE_ROW) {
    Row r;
    r.pair_id = sqlite3_column_int64(s, 0);
    r.rows = sqlite3_column_int64(s, 1);
    r.cols = sqlite3_column_int64(s, 2);
    r.data.resize(static_cast<size_t>(sqlite3_column_bytes(s, 3)) / 4);
    if (!r.data.empty()) std::memcpy(r.data.data(), sqlite3_column_blob(s, 3), r.data.size() * 4);
    if (sqlite3_column_count(s) > 4) {
      r.config = sqlite3_column_int64(s, 4);
      r.h.resize(static_cast<size_t>(sqlite3_column_bytes(s, 5)) / 8);
      if (!r.h.empty()) std::memcpy(r.h.data(), sqlite3_column_blob(s, 5), r.h.size() * 8);
    }
    rows.push_back(r);
  }
  sqlite3_finalize(s);
  sqlite3_close(c);
  return rows;
}

// b.jpg is written first (image_id 1), a.jpg second (image_id 2).
std::string MakeDatabase(const fs::path& dir, std::vector<int>* order) {
  const int n = 66;
  order->resize(n);
  std::iota(order->begin(), order->end(), 0);
  std::mt19937 rng(test::TestSeed() + 1);
  std::shuffle(order->begin(), order->end(), rng);
  std::vector<int> identity(n);
  std::iota(identity.begin(), identity.end(), 0);
  FeatureWriterOptions o;
  o.format = FeatureFormat::kColmapDb;
  o.output = (dir / "database.db").string();
  auto w = FeatureWriter::Create(o);
  w->Write(Synthetic("b.jpg", identity));
  w->Write(Synthetic("a.jpg", *order));
  w->Commit();
  return o.output;
}

TEST(ColmapDbMatches, KnownAnswerUnderColmapsPairId) {
  std::vector<int> order;
  const std::string db = MakeDatabase(test::ScratchDir(), &order);
  EXPECT_EQ(ListDatabaseImages(db), (std::vector<std::string>{"a.jpg", "b.jpg"}));
  MatchFeaturesOptions o;
  o.database = db;
  o.verify = GeometricVerification::kHomography;
  const MatchFeaturesSummary s = MatchFeatures({{"a.jpg", "b.jpg", ""}}, o);
  EXPECT_EQ(s.written, 1);
  EXPECT_EQ(s.matches, 66);
  const std::vector<Row> m = Rows(db, "SELECT pair_id, rows, cols, data FROM matches");
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].pair_id, 1 * kMaxId + 2);
  EXPECT_EQ(m[0].rows, 66);
  EXPECT_EQ(m[0].cols, 2);
  ASSERT_EQ(m[0].data.size(), 132u);
  // Column 0 indexes image 1 (b.jpg): a's row i is b's row order[i].
  for (size_t k = 0; k < 66; ++k) {
    const uint32_t in_b = m[0].data[2 * k], in_a = m[0].data[2 * k + 1];
    ASSERT_LT(in_a, 66u);
    EXPECT_EQ(in_b, static_cast<uint32_t>(order[in_a]));
  }
  const std::vector<Row> g =
      Rows(db, "SELECT pair_id, rows, cols, data, config, H FROM two_view_geometries");
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(g[0].pair_id, 1 * kMaxId + 2);
  EXPECT_EQ(g[0].rows, 66);
  EXPECT_EQ(g[0].config, 4);  // PLANAR
  ASSERT_EQ(g[0].h.size(), 9u);
  const double scale = g[0].h[8];
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(g[0].h[i] / scale, i % 4 == 0 ? 1 : 0, 1e-6) << i;

  // Resume: the pair is there; other settings are refused; without resume it is redone.
  o.resume = true;
  EXPECT_EQ(MatchFeatures({{"b.jpg", "a.jpg", ""}}, o).skipped, 1);
  MatchFeaturesOptions other = o;
  other.verify = GeometricVerification::kFundamental;
  EXPECT_THROW(MatchFeatures({{"a.jpg", "b.jpg", ""}}, other), InvalidArgument);
  other.resume = false;
  other.verify = GeometricVerification::kNone;
  EXPECT_EQ(MatchFeatures({{"a.jpg", "b.jpg", ""}}, other).written, 1);
  EXPECT_TRUE(Rows(db, "SELECT pair_id, rows, cols, data FROM two_view_geometries").empty())
      << "without --verify and without resume, the old geometries are gone";
  EXPECT_EQ(Rows(db, "SELECT pair_id, rows, cols, data FROM matches").size(), 1u);
}

TEST(ColmapDbMatches, Errors) {
  std::vector<int> order;
  const std::string db = MakeDatabase(test::ScratchDir(), &order);
  MatchFeaturesOptions o;
  o.database = db;
  try {
    MatchFeatures({{"a.jpg", "c.jpg", "pairs.txt:3"}}, o);
    ADD_FAILURE() << "an unknown image accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("pairs.txt:3: image 'c.jpg'"), std::string::npos)
        << e.what();
  }
  o.features = "x.h5";
  EXPECT_FALSE(o.Check(nullptr));
  o.features.clear();
  o.database = (test::ScratchDir() / "missing.db").string();
  EXPECT_THROW(MatchFeatures({{"a.jpg", "b.jpg", ""}}, o), IoError);
  EXPECT_THROW(ListDatabaseImages(o.database), IoError);
}

}  // namespace
}  // namespace ness
