// SPDX-License-Identifier: MIT
// ColmapDbMatches (colmap_db_matches.hpp). Matches are stored as COLMAP stores them: the pair's
// ids ordered (image_id1 < image_id2, the columns swapped when the pair is the other way), the
// 3 x 3 matrices F, E, H as float64 row-major, qvec (1, 0, 0, 0) and tvec 0 (not estimated).
#include "libness/src/match/colmap_db_matches.hpp"

#include <filesystem>
#include <system_error>

#include "ness/error.hpp"

namespace ness::match_internal {

namespace {

const char* kFeatureQuery =
    "SELECT images.name, images.image_id FROM images JOIN keypoints ON images.image_id = "
    "keypoints.image_id JOIN descriptors ON images.image_id = descriptors.image_id";

std::vector<double> RowMajor(const cv::Mat& m) {
  std::vector<double> v(9, 0.0);
  if (m.rows == 3 && m.cols == 3 && m.type() == CV_64F) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) v[static_cast<size_t>(3 * r + c)] = m.at<double>(r, c);
    }
  }
  return v;
}

}  // namespace

std::vector<std::string> ListColmapDbImages(const std::string& database) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(database, ec)) {
    throw IoError(database + ": no such database (make it with ness extract --format colmap-db)");
  }
  io::SqliteDb db(database, true);
  io::CheckColmapSchema(&db);
  io::SqliteStmt q = db.Prepare(std::string(kFeatureQuery) + " ORDER BY images.name");
  std::vector<std::string> names;
  while (q.Step()) names.push_back(q.Text(0));
  return names;
}

ColmapDbMatches::ColmapDbMatches(const MatchFeaturesOptions& options, const io::Settings& settings)
    : path_(options.database), verify_(options.verify) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path_, ec)) {
    throw IoError(path_ + ": no such database (make it with ness extract --format colmap-db)");
  }
  file_ = std::make_unique<io::ColmapDbWorkingFile>(path_, true);
  io::SqliteDb* db = file_->db();
  io::CheckColmapSchema(db);
  db->Exec(std::string("CREATE TABLE IF NOT EXISTS ") + io::kColmapMatchSettingsTable +
           " (key TEXT PRIMARY KEY NOT NULL, value TEXT NOT NULL)");
  if (options.resume) {
    const io::Settings recorded = io::ReadSettingsTable(db, io::kColmapMatchSettingsTable);
    io::SqliteStmt any = db->Prepare("SELECT count(*) FROM matches");
    any.Step();
    if (any.Int(0) > 0 && recorded.empty()) {
      throw InvalidArgument(path_ +
                            " holds matches that record no ness match settings (made by "
                            "another matcher?); --resume cannot check them: rerun without it");
    }
    if (!recorded.empty()) {
      const std::string mismatch = io::CompareSettingsTable(path_, recorded, settings);
      if (!mismatch.empty()) throw InvalidArgument(mismatch);
    }
    io::SqliteStmt q = db->Prepare("SELECT pair_id FROM matches");
    while (q.Step()) pairs_.insert(q.Int(0));
  } else {
    db->Exec("DELETE FROM matches; DELETE FROM two_view_geometries");
  }
  io::WriteSettingsTable(db, io::kColmapMatchSettingsTable, settings);
  io::SqliteStmt q = db->Prepare(kFeatureQuery);
  while (q.Step()) {
    images_.insert(q.Text(0));
    ids_[q.Text(0)] = q.Int(1);
  }
}

void ColmapDbMatches::DescriptorShape(const std::string& name,
                                      long long* num_keypoints,
                                      long long* dim) const {
  io::SqliteDb* db = file_->db();
  io::SqliteStmt q = db->Prepare(
      "SELECT keypoints.rows, keypoints.cols, length(keypoints.data), descriptors.rows, "
      "descriptors.cols, length(descriptors.data) FROM keypoints JOIN descriptors ON "
      "keypoints.image_id = descriptors.image_id WHERE keypoints.image_id = ?");
  q.Bind(1, IdOf(name));
  if (!q.Step()) throw IoError(path_ + ": image '" + name + "' has no keypoints or descriptors");
  const int64_t n = q.Int(0), kc = q.Int(1), kb = q.Int(2), dn = q.Int(3), dc = q.Int(4),
                db_bytes = q.Int(5);
  if (n < 0 || (kc != 2 && kc != 4 && kc != 6) || kb != n * kc * 4) {
    throw IoError(path_ + ": image '" + name + "': keypoints of " + std::to_string(n) + " x " +
                  std::to_string(kc) + " in " + std::to_string(kb) +
                  " bytes (expected rows x 2, 4 or 6 float32)");
  }
  if (dn != n || dc < 1 || db_bytes != dn * dc) {
    throw IoError(path_ + ": image '" + name + "': descriptors of " + std::to_string(dn) + " x " +
                  std::to_string(dc) + " in " + std::to_string(db_bytes) + " bytes (expected " +
                  std::to_string(n) + " rows of uint8, one per keypoint)");
  }
  *num_keypoints = n;
  *dim = dc;
}

io::StoredFeatures ColmapDbMatches::Read(const std::string& name) const {
  long long n = 0, d = 0;
  DescriptorShape(name, &n, &d);
  io::SqliteDb* db = file_->db();
  io::SqliteStmt q = db->Prepare(
      "SELECT keypoints.cols, keypoints.data, descriptors.data FROM keypoints JOIN descriptors "
      "ON keypoints.image_id = descriptors.image_id WHERE keypoints.image_id = ?");
  q.Bind(1, IdOf(name));
  if (!q.Step()) throw IoError(path_ + ": image '" + name + "': cannot read its features");
  const auto cols = static_cast<int>(q.Int(0));
  const std::vector<uint8_t> kp = q.Blob(1), desc = q.Blob(2);
  io::StoredFeatures f;
  f.keypoints.create(static_cast<int>(n), 2, CV_32F);
  const auto* values = reinterpret_cast<const float*>(kp.data());
  for (int i = 0; i < n; ++i) {
    f.keypoints.at<float>(i, 0) = values[static_cast<size_t>(i) * cols];
    f.keypoints.at<float>(i, 1) = values[static_cast<size_t>(i) * cols + 1];
  }
  if (n == 0) {
    f.descriptors = cv::Mat(0, static_cast<int>(d), CV_32F);
  } else {
    cv::Mat(static_cast<int>(n), static_cast<int>(d), CV_8U, const_cast<uint8_t*>(desc.data()))
        .convertTo(f.descriptors, CV_32F);
  }
  return f;
}

bool ColmapDbMatches::Contains(const ImagePair& pair) const {
  return pairs_.count(io::ColmapPairId(IdOf(pair.name0), IdOf(pair.name1))) > 0;
}

void ColmapDbMatches::Write(const ImagePair& pair, const PairResult& result) {
  bool swapped = false;
  const int64_t pair_id = io::ColmapPairId(IdOf(pair.name0), IdOf(pair.name1), &swapped);
  auto blob = [&](const std::vector<std::pair<int, int>>& matches) {
    std::vector<uint32_t> data;
    data.reserve(matches.size() * 2);
    for (const auto& [i0, i1] : matches) {
      data.push_back(static_cast<uint32_t>(swapped ? i1 : i0));
      data.push_back(static_cast<uint32_t>(swapped ? i0 : i1));
    }
    return data;
  };
  io::SqliteDb* db = file_->db();
  db->Exec("SAVEPOINT ness_pair");
  try {
    const std::vector<uint32_t> all = blob(result.candidates);
    io::SqliteStmt put = db->Prepare(
        "INSERT OR REPLACE INTO matches (pair_id, rows, cols, data) VALUES (?, ?, 2, ?)");
    put.Bind(1, pair_id)
        .Bind(2, static_cast<int64_t>(all.size() / 2))
        .BindBlob(3, all.data(), all.size() * sizeof(uint32_t))
        .Run();
    if (verify_ != GeometricVerification::kNone) {
      std::vector<std::pair<int, int>> inliers;
      for (size_t i = 0; i < result.matches0.size(); ++i) {
        if (result.matches0[i] >= 0) inliers.emplace_back(static_cast<int>(i), result.matches0[i]);
      }
      const bool found = !result.model.empty() && !inliers.empty();
      const std::vector<uint32_t> data = blob(found ? inliers : std::vector<std::pair<int, int>>{});
      io::ColmapTwoViewConfig config = io::ColmapTwoViewConfig::kDegenerate;
      std::vector<double> F(9, 0.0), E(9, 0.0), H(9, 0.0);
      if (found) {
        // The model maps image 0 to image 1; COLMAP's maps image_id1 to image_id2.
        cv::Mat model = swapped ? cv::Mat(result.model.t()) : result.model;
        if (swapped && verify_ == GeometricVerification::kHomography) model = result.model.inv();
        if (verify_ == GeometricVerification::kFundamental) {
          config = io::ColmapTwoViewConfig::kUncalibrated;
          F = RowMajor(model);
        } else {
          config = io::ColmapTwoViewConfig::kPlanar;
          H = RowMajor(model);
        }
      }
      const double qvec[4] = {1, 0, 0, 0}, tvec[3] = {0, 0, 0};
      io::SqliteStmt geo = db->Prepare(
          "INSERT OR REPLACE INTO two_view_geometries (pair_id, rows, cols, data, config, F, E, "
          "H, qvec, tvec) VALUES (?, ?, 2, ?, ?, ?, ?, ?, ?, ?)");
      geo.Bind(1, pair_id)
          .Bind(2, static_cast<int64_t>(data.size() / 2))
          .BindBlob(3, data.data(), data.size() * sizeof(uint32_t))
          .Bind(4, static_cast<int64_t>(config))
          .BindBlob(5, F.data(), 9 * sizeof(double))
          .BindBlob(6, E.data(), 9 * sizeof(double))
          .BindBlob(7, H.data(), 9 * sizeof(double))
          .BindBlob(8, qvec, sizeof qvec)
          .BindBlob(9, tvec, sizeof tvec)
          .Run();
    }
    db->Exec("RELEASE ness_pair");
  } catch (...) {
    db->Exec("ROLLBACK TO ness_pair; RELEASE ness_pair");
    throw;
  }
  pairs_.insert(pair_id);
}

}  // namespace ness::match_internal
