// SPDX-License-Identifier: MIT
// ColmapDbWriter: per image one `images` row (and a `cameras` row, or the single camera), its
// `keypoints` N x 6 float32 (x, y, scale, 0, 0, scale: COLMAP's affine shape of an upright
// keypoint) and `descriptors` N x 128 uint8, in one savepoint, so an image is all there or
// absent. See colmap_db_writer.hpp and docs/matching.md, section "COLMAP database".
#include "libness/src/io/colmap_db_writer.hpp"

#include <cstdint>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "ness/error.hpp"

#include "libness/src/io/colmap_db.hpp"
#include "libness/src/io/colmap_descriptors.hpp"
#include "libness/src/io/feature_arrays.hpp"

namespace ness::io {

namespace {

class ColmapDbWriter : public FeatureWriter {
 public:
  explicit ColmapDbWriter(const FeatureWriterOptions& options) : options_(options) {
    file_ = std::make_unique<ColmapDbWorkingFile>(options_.output, options_.resume);
    try {
      SqliteDb* db = file_->db();
      if (file_->copied()) ReadExisting(db);
      CreateColmapSchema(db);
      WriteSettingsTable(db, kColmapExtractSettingsTable, options_.attributes);
    } catch (...) {
      file_->Abandon();  // the working copy is removed; the output stays as it was
      throw;
    }
  }

  bool Contains(const std::string& name) const override { return names_.count(name) > 0; }

  std::string PathFor(const std::string&) const override { return options_.output; }

  std::vector<std::string> stale_files_removed() const override {
    return file_->stale_files_removed();
  }

  std::vector<PlannedFile> PlannedFiles(const std::vector<std::string>&) const override {
    return {{options_.output, "", "the output"}};
  }

  void Write(const ImageFeatures& f) override {
    if (!file_->valid()) throw InvalidArgument(options_.output + ": Write after Commit");
    CheckImageName(f.name);
    const std::vector<uint8_t> descriptors = ColmapDescriptorBytes(f);
    std::vector<float> keypoints;
    keypoints.reserve(f.keypoints.size() * 6);
    for (const Keypoint& k : f.keypoints) {
      // ness's convention is COLMAP's (first pixel centre at 0.5, 0.5): unchanged.
      keypoints.insert(keypoints.end(), {k.x, k.y, f.keypoint_scale, 0.0f, 0.0f, f.keypoint_scale});
    }
    SqliteDb* db = file_->db();
    const int64_t single_camera = single_camera_;  // a rolled-back camera is not kept
    db->Exec("SAVEPOINT ness_image");
    try {
      const int64_t image_id = ImageRow(db, f);
      const auto n = static_cast<int64_t>(f.keypoints.size());
      for (const char* table : {"keypoints", "descriptors"}) {
        const bool is_keypoints = table[0] == 'k';
        SqliteStmt put = db->Prepare(std::string("INSERT OR REPLACE INTO ") + table +
                                     " (image_id, rows, cols, data) VALUES (?, ?, ?, ?)");
        put.Bind(1, image_id).Bind(2, n).Bind(3, static_cast<int64_t>(is_keypoints ? 6 : 128));
        if (is_keypoints) {
          put.BindBlob(4, keypoints.data(), keypoints.size() * sizeof(float));
        } else {
          put.BindBlob(4, descriptors.data(), descriptors.size());
        }
        put.Run();
      }
      db->Exec("RELEASE ness_image");
    } catch (...) {
      single_camera_ = single_camera;
      db->Exec("ROLLBACK TO ness_image; RELEASE ness_image");
      throw;
    }
    names_.insert(f.name);
  }

  void Checkpoint() override { file_->Checkpoint(); }

  void Commit() override { file_->Commit(); }

 private:
  // The images a resumed database holds (those with keypoints) after its schema and settings
  // are checked.
  void ReadExisting(SqliteDb* db) {
    CheckColmapSchema(db);
    if (!db->HasTable(kColmapExtractSettingsTable)) {
      throw InvalidArgument(options_.output +
                            " records no ness settings (no table ness_settings: not made by "
                            "ness extract?), so --resume cannot check that its features match "
                            "this run; choose another output");
    }
    const std::string mismatch = CompareSettingsTable(
        options_.output, ReadSettingsTable(db, kColmapExtractSettingsTable), options_.attributes);
    if (!mismatch.empty()) throw InvalidArgument(mismatch);
    SqliteStmt q = db->Prepare(
        "SELECT images.name FROM images JOIN keypoints ON images.image_id = keypoints.image_id "
        "JOIN descriptors ON images.image_id = descriptors.image_id");
    while (q.Step()) names_.insert(q.Text(0));
  }

  // The image_id of `f.name`: its existing row, else a new one with its camera.
  int64_t ImageRow(SqliteDb* db, const ImageFeatures& f) {
    SqliteStmt find = db->Prepare("SELECT image_id FROM images WHERE name = ?");
    find.Bind(1, f.name);
    if (find.Step()) return find.Int(0);
    const int64_t camera_id = CameraFor(db, f);
    SqliteStmt add = db->Prepare("INSERT INTO images (name, camera_id) VALUES (?, ?)");
    add.Bind(1, f.name).Bind(2, camera_id).Run();
    return sqlite3_last_insert_rowid(db->get());
  }

  int64_t CameraFor(SqliteDb* db, const ImageFeatures& f) {
    const ColmapCameraOptions& c = options_.camera;
    if (c.single_camera) {
      if (single_camera_ < 0) {
        SqliteStmt q = db->Prepare(
            "SELECT cameras.camera_id, cameras.width, cameras.height FROM images JOIN cameras ON "
            "images.camera_id = cameras.camera_id ORDER BY images.image_id LIMIT 1");
        if (q.Step()) {
          single_camera_ = q.Int(0);
          single_width_ = q.Int(1);
          single_height_ = q.Int(2);
        }
      }
      if (single_camera_ >= 0) {
        if (f.width != single_width_ || f.height != single_height_) {
          throw InvalidArgument(
              options_.output + ": image '" + f.name + "' is " + std::to_string(f.width) + " x " +
              std::to_string(f.height) + " pixels, but --single-camera's camera is " +
              std::to_string(single_width_) + " x " + std::to_string(single_height_));
        }
        return single_camera_;
      }
    }
    const std::vector<double> params =
        c.params.empty() ? DefaultColmapCameraParams(c.model, f.width, f.height) : c.params;
    SqliteStmt add = db->Prepare(
        "INSERT INTO cameras (model, width, height, params, prior_focal_length) VALUES (?, ?, ?, "
        "?, ?)");
    add.Bind(1, static_cast<int64_t>(ColmapCameraModelId(c.model)))
        .Bind(2, static_cast<int64_t>(f.width))
        .Bind(3, static_cast<int64_t>(f.height))
        .BindBlob(4, params.data(), params.size() * sizeof(double))
        .Bind(5, static_cast<int64_t>(c.params.empty() ? 0 : 1))
        .Run();
    const int64_t id = sqlite3_last_insert_rowid(db->get());
    if (c.single_camera) {
      single_camera_ = id;
      single_width_ = f.width;
      single_height_ = f.height;
    }
    return id;
  }

  FeatureWriterOptions options_;
  std::unique_ptr<ColmapDbWorkingFile> file_;
  std::set<std::string> names_;
  int64_t single_camera_ = -1;
  int64_t single_width_ = 0, single_height_ = 0;
};

}  // namespace

std::unique_ptr<FeatureWriter> CreateColmapDbWriter(const FeatureWriterOptions& options) {
  return std::make_unique<ColmapDbWriter>(options);
}

}  // namespace ness::io
