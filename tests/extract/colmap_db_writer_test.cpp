// SPDX-License-Identifier: MIT
// The colmap-db feature writer (libness/src/io/colmap_db_writer.cpp), read back with the SQLite C
// API: COLMAP 3.8's tables and column types, keypoint and descriptor blobs, cameras (default,
// given, single), pair ids, resume adding only new images and refusing other settings, a run
// without resume replacing the database, no output before Commit, and a hard stop keeping the
// last checkpoint.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "ness/error.hpp"
#include "ness/feature_io.hpp"

#include "libness/src/io/colmap_db.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

ImageFeatures MakeFeatures(const std::string& name, int n, int width = 640, int height = 480) {
  ImageFeatures f;
  f.name = name;
  f.width = width;
  f.height = height;
  f.descriptors.create(n, 128, CV_32F);
  for (int i = 0; i < n; ++i) {
    Keypoint k;
    k.x = 0.5f + static_cast<float>(i);
    k.y = 10.25f + 0.5f * static_cast<float>(i);
    f.keypoints.push_back(k);
    for (int j = 0; j < 128; ++j) f.descriptors.at<float>(i, j) = static_cast<float>((i + j) % 256);
  }
  f.descriptor_kind = "sift";
  f.keypoint_scale = 2.5f;
  return f;
}

FeatureWriterOptions Options(const std::string& path, bool resume = false) {
  FeatureWriterOptions o;
  o.format = FeatureFormat::kColmapDb;
  o.output = path;
  o.resume = resume;
  o.attributes = {{"detector", "shi-tomasi"}, {"num_keypoints", "8"}};
  return o;
}

// Rows of `sql`, each column as text (blobs as their byte count "<n>B").
std::vector<std::vector<std::string>> Query(const std::string& db, const std::string& sql) {
  sqlite3* c = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &c, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK) << db;
  sqlite3_stmt* s = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(c, sql.c_str(), -1, &s, nullptr), SQLITE_OK) << sqlite3_errmsg(c);
  std::vector<std::vector<std::string>> rows;
  while (s && sqlite3_step(s) == SQLITE_ROW) {
    std::vector<std::string> row;
    for (int i = 0; i < sqlite3_column_count(s); ++i) {
      if (sqlite3_column_type(s, i) == SQLITE_BLOB) {
        row.push_back(std::to_string(sqlite3_column_bytes(s, i)) + "B");
      } else {
        const auto* t = reinterpret_cast<const char*>(sqlite3_column_text(s, i));
        row.push_back(t ? t : "NULL");
      }
    }
    rows.push_back(row);
  }
  sqlite3_finalize(s);
  sqlite3_close(c);
  return rows;
}

std::vector<uint8_t> Blob(const std::string& db, const std::string& sql) {
  sqlite3* c = nullptr;
  sqlite3_open_v2(db.c_str(), &c, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(c, sql.c_str(), -1, &s, nullptr);
  std::vector<uint8_t> out;
  if (s && sqlite3_step(s) == SQLITE_ROW) {
    const auto* p = static_cast<const uint8_t*>(sqlite3_column_blob(s, 0));
    out.assign(p, p + sqlite3_column_bytes(s, 0));
  }
  sqlite3_finalize(s);
  sqlite3_close(c);
  return out;
}

// "name type, name type, ..." of a table, from PRAGMA table_info.
std::string Columns(const std::string& db, const std::string& table) {
  std::string out;
  for (const auto& r : Query(db, "PRAGMA table_info(" + table + ")")) {
    out += (out.empty() ? "" : ", ") + r[1] + " " + r[2];
  }
  return out;
}

TEST(ColmapDbWriter, WritesColmap38Schema) {
  const std::string db = (test::ScratchDir() / "database.db").string();
  auto w = FeatureWriter::Create(Options(db));
  w->Write(MakeFeatures("a.jpg", 5));
  w->Write(MakeFeatures("sub/b.jpg", 3));
  EXPECT_FALSE(fs::exists(db)) << "nothing at the output before Commit";
  w->Commit();
  // COLMAP 3.8's `colmap database_creator` makes exactly these columns.
  EXPECT_EQ(Columns(db, "cameras"),
            "camera_id INTEGER, model INTEGER, width INTEGER, height INTEGER, params BLOB, "
            "prior_focal_length INTEGER");
  EXPECT_EQ(Columns(db, "images"),
            "image_id INTEGER, name TEXT, camera_id INTEGER, prior_qw REAL, prior_qx REAL, "
            "prior_qy REAL, prior_qz REAL, prior_tx REAL, prior_ty REAL, prior_tz REAL");
  for (const char* t : {"keypoints", "descriptors"}) {
    EXPECT_EQ(Columns(db, t), "image_id INTEGER, rows INTEGER, cols INTEGER, data BLOB") << t;
  }
  EXPECT_EQ(Columns(db, "matches"), "pair_id INTEGER, rows INTEGER, cols INTEGER, data BLOB");
  EXPECT_EQ(Columns(db, "two_view_geometries"),
            "pair_id INTEGER, rows INTEGER, cols INTEGER, data BLOB, config INTEGER, F BLOB, "
            "E BLOB, H BLOB, qvec BLOB, tvec BLOB");
  EXPECT_EQ(Query(db, "SELECT name FROM images ORDER BY image_id"),
            (std::vector<std::vector<std::string>>{{"a.jpg"}, {"sub/b.jpg"}}));
  EXPECT_EQ(Query(db, "SELECT rows, cols, data FROM keypoints ORDER BY image_id"),
            (std::vector<std::vector<std::string>>{{"5", "6", "120B"}, {"3", "6", "72B"}}));
  EXPECT_EQ(Query(db, "SELECT rows, cols, data FROM descriptors ORDER BY image_id"),
            (std::vector<std::vector<std::string>>{{"5", "128", "640B"}, {"3", "128", "384B"}}));
  // Keypoints: x, y unchanged (ness's convention is COLMAP's), shape scale * identity.
  const std::vector<uint8_t> kp = Blob(db, "SELECT data FROM keypoints WHERE image_id = 1");
  std::vector<float> v(kp.size() / 4);
  std::memcpy(v.data(), kp.data(), kp.size());
  EXPECT_EQ(std::vector<float>(v.begin() + 6, v.begin() + 12),
            (std::vector<float>{1.5f, 10.75f, 2.5f, 0.f, 0.f, 2.5f}));
  const std::vector<uint8_t> desc = Blob(db, "SELECT data FROM descriptors WHERE image_id = 1");
  EXPECT_EQ(desc[128 + 3], 4);  // row 1, column 3: (1 + 3) % 256
  // Default cameras: SIMPLE_RADIAL (id 2), focal 1.2 * max(w, h), centre, k = 0, one per image.
  EXPECT_EQ(Query(db, "SELECT camera_id, model, width, height, prior_focal_length FROM cameras"),
            (std::vector<std::vector<std::string>>{{"1", "2", "640", "480", "0"},
                                                   {"2", "2", "640", "480", "0"}}));
  const std::vector<uint8_t> p = Blob(db, "SELECT params FROM cameras WHERE camera_id = 1");
  ASSERT_EQ(p.size(), 4 * sizeof(double));
  double params[4];
  std::memcpy(params, p.data(), sizeof params);
  EXPECT_EQ(std::vector<double>(params, params + 4), (std::vector<double>{768, 320, 240, 0}));
  EXPECT_EQ(Query(db, "SELECT value FROM ness_settings WHERE key = 'detector'"),
            (std::vector<std::vector<std::string>>{{"shi-tomasi"}}));
  EXPECT_TRUE(Query(db, "SELECT * FROM matches").empty());
}

TEST(ColmapDbWriter, PairIdIsColmaps) {
  EXPECT_EQ(io::ColmapPairId(1, 2), 2147483647LL + 2);
  bool swapped = false;
  EXPECT_EQ(io::ColmapPairId(7, 3, &swapped), 3 * 2147483647LL + 7);
  EXPECT_TRUE(swapped);
  EXPECT_EQ(io::ColmapImageIdsOf(3 * 2147483647LL + 7), std::make_pair(int64_t{3}, int64_t{7}));
}

TEST(ColmapDbWriter, CameraOptions) {
  const std::map<std::string, size_t> counts = {
      {"SIMPLE_PINHOLE", 3}, {"PINHOLE", 4}, {"SIMPLE_RADIAL", 4}, {"RADIAL", 5}, {"OPENCV", 8}};
  for (const auto& [model, n] : counts) {
    ColmapCameraOptions c;
    c.model = model;
    EXPECT_TRUE(c.Check(nullptr)) << model;
    c.params.assign(n, 1.0);
    EXPECT_TRUE(c.Check(nullptr)) << model;
    c.params.assign(n + 1, 1.0);
    std::string error;
    EXPECT_FALSE(c.Check(&error)) << model;
    EXPECT_NE(error.find(model + " takes " + std::to_string(n)), std::string::npos) << error;
    EXPECT_EQ(io::DefaultColmapCameraParams(model, 400, 300).size(), n);
  }
  ColmapCameraOptions bad;
  bad.model = "FISHEYE";
  EXPECT_FALSE(bad.Check(nullptr));
  bad.model = "PINHOLE";
  bad.params = {1, 2, NAN, 4};
  EXPECT_FALSE(bad.Check(nullptr));
  FeatureWriterOptions o = Options((test::ScratchDir() / "x.db").string());
  o.camera = bad;
  EXPECT_THROW(FeatureWriter::Create(o), InvalidArgument);
}

TEST(ColmapDbWriter, GivenAndSingleCamera) {
  const std::string db = (test::ScratchDir() / "database.db").string();
  FeatureWriterOptions o = Options(db);
  o.camera.model = "PINHOLE";
  o.camera.params = {300, 310, 200, 150};
  o.camera.single_camera = true;
  auto w = FeatureWriter::Create(o);
  w->Write(MakeFeatures("a.jpg", 2, 400, 300));
  w->Write(MakeFeatures("b.jpg", 2, 400, 300));
  EXPECT_THROW(w->Write(MakeFeatures("c.jpg", 2, 640, 480)), InvalidArgument);
  w->Commit();
  EXPECT_EQ(Query(db,
                  "SELECT camera_id, model, width, height, params, prior_focal_length FROM "
                  "cameras"),
            (std::vector<std::vector<std::string>>{{"1", "1", "400", "300", "32B", "1"}}));
  EXPECT_EQ(Query(db, "SELECT name, camera_id FROM images ORDER BY name"),
            (std::vector<std::vector<std::string>>{{"a.jpg", "1"}, {"b.jpg", "1"}}))
      << "the refused image left nothing";
}

TEST(ColmapDbWriter, ResumeAddsOnlyNewImagesAndReplacesOtherwise) {
  const std::string db = (test::ScratchDir() / "database.db").string();
  {
    auto w = FeatureWriter::Create(Options(db));
    w->Write(MakeFeatures("a.jpg", 4));
    w->Commit();
  }
  {
    auto w = FeatureWriter::Create(Options(db, true));
    EXPECT_TRUE(w->Contains("a.jpg"));
    EXPECT_FALSE(w->Contains("b.jpg"));
    w->Write(MakeFeatures("b.jpg", 2));
    w->Checkpoint();
    EXPECT_EQ(Query(db, "SELECT count(*) FROM images"),
              (std::vector<std::vector<std::string>>{{"2"}}))
        << "a checkpoint makes the output hold b.jpg";
    w->Write(MakeFeatures("c.jpg", 2));
    // No Commit: the output keeps its last checkpoint.
  }
  EXPECT_EQ(Query(db, "SELECT image_id, name FROM images ORDER BY image_id"),
            (std::vector<std::vector<std::string>>{{"1", "a.jpg"}, {"2", "b.jpg"}}));
  for (const auto& f : fs::directory_iterator(fs::path(db).parent_path())) {
    EXPECT_EQ(f.path().filename().string().find(".tmp."), std::string::npos) << f.path();
  }
  FeatureWriterOptions other = Options(db, true);
  other.attributes["num_keypoints"] = "9";
  try {
    FeatureWriter::Create(other);
    ADD_FAILURE() << "resume with other settings accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("num_keypoints = 8"), std::string::npos) << e.what();
  }
  {
    auto w = FeatureWriter::Create(Options(db));  // no resume: replaced
    EXPECT_FALSE(w->Contains("a.jpg"));
    w->Write(MakeFeatures("z.jpg", 1));
    w->Commit();
  }
  EXPECT_EQ(Query(db, "SELECT image_id, name FROM images"),
            (std::vector<std::vector<std::string>>{{"1", "z.jpg"}}));
}

TEST(ColmapDbWriter, HardStopKeepsTheCheckpointAndResumeRemovesTheStaleCopy) {
  const std::string db = (test::ScratchDir() / "database.db").string();
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    auto w = FeatureWriter::Create(Options(db));
    w->Write(MakeFeatures("a.jpg", 3));
    w->Checkpoint();
    w->Write(MakeFeatures("b.jpg", 3));
    _exit(0);  // as SIGKILL: no destructor, no Commit; the working copy stays behind
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  EXPECT_EQ(Query(db, "SELECT name FROM images"),
            (std::vector<std::vector<std::string>>{{"a.jpg"}}));
  auto w = FeatureWriter::Create(Options(db, true));
  EXPECT_EQ(w->stale_files_removed().size(), 1u) << "the dead run's working copy";
  EXPECT_TRUE(w->Contains("a.jpg"));
  EXPECT_FALSE(w->Contains("b.jpg"));
}

TEST(ColmapDbWriter, RefusesWhatIsNotADatabaseAndASecondWriter) {
  const fs::path dir = test::ScratchDir();
  const std::string junk = (dir / "junk.db").string();
  {
    std::FILE* f = std::fopen(junk.c_str(), "w");
    for (int i = 0; i < 100; ++i) std::fputs("not an sqlite file\n", f);
    std::fclose(f);
  }
  EXPECT_THROW(FeatureWriter::Create(Options(junk, true)), IoError);
  const std::string db = (dir / "database.db").string();
  auto w = FeatureWriter::Create(Options(db));
  EXPECT_THROW(FeatureWriter::Create(Options(db)), IoError);
  ImageFeatures no_desc = MakeFeatures("n.jpg", 2);
  no_desc.descriptors = cv::Mat();
  EXPECT_THROW(w->Write(no_desc), InvalidArgument);
}

}  // namespace
}  // namespace ness
