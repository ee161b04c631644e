// SPDX-License-Identifier: MIT
// Writing extracted features for downstream tools: an HDF5 file in the hloc layout, COLMAP's
// feature-import text files, or one NumPy .npz per image; plus dense score maps as .npy and
// keypoint drawings as PNG. Every file is written to a temporary file and renamed into place,
// so an output is either absent, the previous version, or complete.
#pragma once

#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "ness/keypoint.hpp"
#include "ness/shard.hpp"

namespace ness {

enum class FeatureFormat { kHdf5, kColmap, kNpz, kColmapDb };

// "hdf5", "colmap", "npz", "colmap-db".
std::string ToString(FeatureFormat format);
// Inverse of ToString; throws InvalidArgument listing the valid names.
FeatureFormat ParseFeatureFormat(const std::string& name);

// What one image produced.
struct ImageFeatures {
  // The image's name in the output: its path relative to the root, '/'-separated
  // ("night/img_01.jpg"). Non-empty, no "." or ".." components, no leading '/'.
  std::string name;
  int width = 0;  // pixels
  int height = 0;
  std::vector<Keypoint> keypoints;  // ness convention: pixel (i, j) has its centre at (i+.5, j+.5)
  // N x D CV_32F, row i describing keypoints[i]; empty when no descriptor was computed.
  cv::Mat descriptors;
  // "sift" (OpenCV SIFT: values are integers in [0, 255]) or "rootsift" (unit L2 norm, values in
  // [0, 1]); decides the uint8 conversion of the COLMAP format. "" when descriptors is empty.
  std::string descriptor_kind;
  // The keypoint scale written to COLMAP files (pixels; the descriptor's support radius).
  float keypoint_scale = 1.0f;
  // Write the per-keypoint `stability` dataset (Keypoint::stability).
  bool has_stability = false;
};

// Outputs, by format:
//  hdf5:   one file; a group per image named ImageFeatures::name (a '/' in the name nests
//          groups, as h5py does), holding `keypoints` N x 2 float32 (x, y), `scores` N float32,
//          `base_scores` N float32, `descriptors` D x N float32 (when present), `stability` N
//          float32 (when present) and `image_size` int64 (width, height). Keypoints use hloc's
//          convention, pixel centres at integer coordinates: the ness coordinate minus 0.5
//          (hloc adds 0.5 back when it imports into COLMAP). The images go into a working
//          file "<output>.tmp.*"; Checkpoint() copies it over <output> (temporary copy, fsync,
//          rename) and Commit() renames it there, so <output> is always complete and readable.
//          The settings (`attributes`) are root attributes, listed in `ness_settings`.
//  colmap: a directory; "<output>/<name>.txt" per image: "N 128", then one line per keypoint
//          "x y scale orientation d1 ... d128" with x, y in COLMAP's convention (the top-left
//          image corner is (0, 0), the first pixel centre (0.5, 0.5): the ness coordinate
//          unchanged), orientation 0 (upright) and uint8 descriptors (SIFT values rounded;
//          RootSIFT scaled by 512, rounded and clamped to 255, as COLMAP converts its own).
//          Needs 128-D descriptors.
//  npz:    a directory; "<output>/<name>.npz" per image with the hdf5 group's arrays (same
//          shapes, dtypes and coordinate convention), stored uncompressed.
//  colmap-db: one COLMAP database file (SQLite, COLMAP 3.8's schema; docs/matching.md, section
//          "COLMAP database"): per image a row of `images` (name), `cameras` (see
//          ColmapCameraOptions), `keypoints` N x 6 float32 (x, y, a11, a12, a21, a22: COLMAP's
//          convention as the colmap format, the affine shape scale * identity, upright) and
//          `descriptors` N x 128 uint8 (the colmap format's conversion). Written through a
//          working copy "<output>.tmp.*" (a copy of <output> when resuming), checkpointed and
//          committed as the hdf5 file; an existing <output> is replaced without resume. The
//          settings are the rows of the table `ness_settings` (key, value).
//  colmap and npz record the settings in "<output>/ness_settings.json".
// Every writer holds an advisory lock on "<output>.lock" (per shard for colmap / npz, see
// FeatureWriterOptions::shard; a second writer of the same output
// is refused with IoError naming the holder's PID) and removes, when it starts, temporary
// files of its output left by processes that no longer run (a run killed with SIGKILL).
// The cameras of the colmap-db format.
struct ColmapCameraOptions {
  // SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL or OPENCV (COLMAP's names).
  std::string model = "SIMPLE_RADIAL";
  // COLMAP's parameters of `model` in its order (SIMPLE_PINHOLE 3: f, cx, cy; PINHOLE 4: fx, fy,
  // cx, cy; SIMPLE_RADIAL 4: f, cx, cy, k; RADIAL 5: f, cx, cy, k1, k2; OPENCV 8: fx, fy, cx,
  // cy, k1, k2, p1, p2), pixels; finite. Empty: from each image's size as COLMAP's
  // feature_extractor does (focal 1.2 * max(width, height), principal point at the centre, no
  // distortion; prior_focal_length 0); given: prior_focal_length 1.
  std::vector<double> params;
  // One camera for every image (they must then have one size), else one per image.
  bool single_camera = false;

  bool Check(std::string* error) const;
};

struct FeatureWriterOptions {
  FeatureFormat format = FeatureFormat::kHdf5;
  std::string output;  // file (hdf5) or directory (colmap, npz)
  // Keep what `output` already holds (Contains() reports it) and add to it. Otherwise an
  // existing hdf5 file is replaced (at the first Checkpoint() or at Commit()); colmap/npz
  // files are overwritten one by one.
  bool resume = false;
  // The settings that made the features (detector, k, thresholds, descriptor, stability, model
  // sha256, ...): string attributes on the hdf5 file's root group, or the colmap/npz settings
  // file. When `output` already records settings, they must be these, key for key (a key on
  // one side only differs too): with resume, else InvalidArgument naming the first differing
  // setting; colmap/npz also refuse other settings without resume (the folder would mix them).
  std::map<std::string, std::string> attributes;
  // The shard of the collection this writer writes (ness/shard.hpp). hdf5: unused (each shard
  // writes its own file, named by the caller with ShardedOutputPath). colmap / npz: every shard
  // writes into the same folder, each under its own lock "<output>.<K>-of-<N>.lock", so that
  // the shards of one folder run side by side (their images, and so their files, are
  // disjoint; `attributes` must then not name the shard, the folder's settings file is shared).
  ShardSpec shard;
  // colmap-db only.
  ColmapCameraOptions camera;
  // hdf5 and npz: scores, base_scores, descriptors and stability as float16 (hloc's as_half;
  // keypoints stay float32). InvalidArgument for the colmap formats, which have their own types.
  bool as_half = false;

  bool Check(std::string* error) const;
};

// A file an extraction run would create or replace, for the checks made before any work
// (CheckExtractionOutputs in ness/extraction.hpp).
struct PlannedFile {
  std::string path;
  std::string folder;  // non-empty: the file must lie inside this folder
  std::string what;    // names the file in messages: "the features of 'a.jpg'"
};

class FeatureWriter {
 public:
  // Throws InvalidArgument when options.Check fails, IoError when the output cannot be opened.
  static std::unique_ptr<FeatureWriter> Create(const FeatureWriterOptions& options);
  // Without Commit() the hdf5 working file is removed and <output> keeps its last checkpoint
  // (or its previous content); colmap/npz files already written stay, each complete.
  virtual ~FeatureWriter() = default;

  // Whether the output already holds this image (from an earlier run when resuming, or from
  // an earlier Write()).
  virtual bool Contains(const std::string& name) const = 0;
  // Adds one image. Throws InvalidArgument for a bad name or shape, IoError on write failure;
  // after an error the output holds no part of this image.
  virtual void Write(const ImageFeatures& features) = 0;
  // Makes the output hold every image written so far, durably (hdf5: a flushed copy of the
  // working file renamed over <output>; it then survives SIGKILL or a power cut, and resume
  // continues from it). The cost grows with the file. Default (colmap, npz): nothing to do.
  virtual void Checkpoint();
  // Makes the output final (hdf5: close and rename). Further writes are not allowed.
  virtual void Commit() = 0;
  // Temporary files of ended runs that the writer removed when it started.
  virtual std::vector<std::string> stale_files_removed() const;
  // Where the image's features go (the hdf5 file, or the per-image file).
  virtual std::string PathFor(const std::string& name) const = 0;
  // The files this writer creates or replaces when the images `names` are written: the output
  // itself (hdf5: the file; colmap / npz: one file per image inside the output folder) and its
  // companions (lock, settings). Default: none.
  virtual std::vector<PlannedFile> PlannedFiles(const std::vector<std::string>& names) const;
  // Pairs (name, other) where the image `name` cannot be written next to `other`, an image of
  // `names` or one already in the output. hdf5: `other` is a group prefix of `name`
  // ("x.jpg" and "x.jpg/y.jpg": a '/' nests groups, so one would delete the other).
  // Default: none.
  virtual std::vector<std::pair<std::string, std::string>> NameConflicts(
      const std::vector<std::string>& names) const;
};

// Writes a CV_32FC1 map as a NumPy .npy float32 array of shape (rows, cols), atomically.
void WriteNpyMap(const std::string& path, const cv::Mat& map);

// `image` (any depth, 1/3/4 channels) as 8-bit BGR with each keypoint drawn as a circle (radius
// 3 px) at its sub-pixel position, brightest (highest score) in yellow, fading to red.
cv::Mat DrawKeypoints(const cv::Mat& image, const std::vector<Keypoint>& keypoints);
// Encodes `image` as PNG and writes it atomically.
void WritePng(const std::string& path, const cv::Mat& image);

}  // namespace ness
