// SPDX-License-Identifier: MIT
// FeatureFormat names, FeatureWriter::Create, .npy score maps and keypoint drawings.
#include "ness/feature_io.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "base/util/check_options.hpp"
#include "base/util/enum_names.hpp"
#include "libness/src/io/colmap_db.hpp"
#include "libness/src/io/npy.hpp"
#include "libness/src/io/writers.hpp"

namespace ness {

namespace {

constexpr util::EnumName<FeatureFormat> kFormatNames[] = {
    {FeatureFormat::kHdf5, "hdf5"},
    {FeatureFormat::kColmap, "colmap"},
    {FeatureFormat::kNpz, "npz"},
    {FeatureFormat::kColmapDb, "colmap-db"},
};

}  // namespace

std::string ToString(FeatureFormat format) { return util::NameOf(kFormatNames, format, "?"); }

FeatureFormat ParseFeatureFormat(const std::string& name) {
  if (const auto format = util::ValueNamed(kFormatNames, name)) return *format;
  throw InvalidArgument("unknown feature format '" + name +
                        "' (valid: " + util::NameList(kFormatNames) + ")");
}

bool ColmapCameraOptions::Check(std::string* error) const {
  const int count = io::ColmapCameraParamCount(model);
  if (count < 0) {
    if (error) {
      *error = "Invalid ColmapCameraOptions::model = '" + model +
               "'. Violated constraint: one of " + io::ColmapCameraModelNames();
    }
    return false;
  }
  if (!params.empty() && static_cast<int>(params.size()) != count) {
    if (error) {
      *error = "Invalid ColmapCameraOptions::params: " + std::to_string(params.size()) +
               " value(s) for " + model + ". Violated constraint: " + model + " takes " +
               std::to_string(count) + " (" + io::ColmapCameraParamNames(model) + ")";
    }
    return false;
  }
  for (double p : params) {
    if (!std::isfinite(p)) {
      if (error) *error = "Invalid ColmapCameraOptions::params. Violated constraint: finite";
      return false;
    }
  }
  return true;
}

bool FeatureWriterOptions::Check(std::string* error) const {
  if (output.empty()) {
    if (error) *error = "Invalid FeatureWriterOptions::output = ''. Violated constraint: non-empty";
    return false;
  }
  std::string shard_error;
  if (!shard.Check(&shard_error)) {
    if (error) *error = "Invalid FeatureWriterOptions::shard: " + shard_error;
    return false;
  }
  if (as_half && format != FeatureFormat::kHdf5 && format != FeatureFormat::kNpz) {
    if (error)
      *error = "Invalid FeatureWriterOptions::as_half: float16 arrays are for hdf5 and npz";
    return false;
  }
  if (format == FeatureFormat::kColmapDb && !camera.Check(error)) return false;
  return true;
}

std::unique_ptr<FeatureWriter> FeatureWriter::Create(const FeatureWriterOptions& options) {
  util::ThrowIfInvalid(options);
  switch (options.format) {
    case FeatureFormat::kHdf5:
      return io::CreateHdf5Writer(options);
    case FeatureFormat::kColmap:
      return io::CreateColmapWriter(options);
    case FeatureFormat::kNpz:
      return io::CreateNpzWriter(options);
    case FeatureFormat::kColmapDb:
      return io::CreateColmapDbWriter(options);
  }
  throw InvalidArgument("unknown feature format");
}

void FeatureWriter::Checkpoint() {}

std::vector<std::string> FeatureWriter::stale_files_removed() const { return {}; }

std::vector<PlannedFile> FeatureWriter::PlannedFiles(const std::vector<std::string>&) const {
  return {};
}

std::vector<std::pair<std::string, std::string>> FeatureWriter::NameConflicts(
    const std::vector<std::string>&) const {
  return {};
}

void WriteNpyMap(const std::string& path, const cv::Mat& map) {
  if (map.type() != CV_32FC1) throw InvalidArgument(path + ": score map must be CV_32FC1");
  std::vector<float> values(map.total());
  for (int r = 0; r < map.rows; ++r) {
    std::copy(
        map.ptr<float>(r), map.ptr<float>(r) + map.cols, values.begin() + size_t(r) * map.cols);
  }
  const auto array = io::MakeFloatArray(
      "map", {static_cast<uint64_t>(map.rows), static_cast<uint64_t>(map.cols)}, values);
  io::WriteFileAtomic(path, io::EncodeNpy(array));
}

cv::Mat DrawKeypoints(const cv::Mat& image, const std::vector<Keypoint>& keypoints) {
  if (image.empty()) throw InvalidArgument("DrawKeypoints: empty image");
  cv::Mat img8;
  switch (image.depth()) {
    case CV_8U:
      img8 = image;
      break;
    case CV_16U:
      image.convertTo(img8, CV_8U, 1.0 / 257.0);
      break;
    case CV_32F:
      image.convertTo(img8, CV_8U, 255.0);
      break;
    default:
      throw InvalidArgument("DrawKeypoints: unsupported image depth");
  }
  cv::Mat bgr;
  if (img8.channels() == 1) {
    cv::cvtColor(img8, bgr, cv::COLOR_GRAY2BGR);
  } else if (img8.channels() == 4) {
    cv::cvtColor(img8, bgr, cv::COLOR_BGRA2BGR);
  } else {
    bgr = img8.clone();
  }
  constexpr int kShift = 4;  // fixed-point sub-pixel drawing, 1/16 px
  const double n = std::max<size_t>(1, keypoints.size());
  for (size_t i = 0; i < keypoints.size(); ++i) {
    const cv::Point2f p = ToOpenCvPoint(keypoints[i]);
    const cv::Point c(static_cast<int>(std::lround(p.x * (1 << kShift))),
                      static_cast<int>(std::lround(p.y * (1 << kShift))));
    const double t = static_cast<double>(i) / n;  // keypoints are in ranking order
    cv::circle(bgr, c, 3 << kShift, cv::Scalar(0, 255.0 * (1.0 - t), 255), 1, cv::LINE_AA, kShift);
  }
  return bgr;
}

void WritePng(const std::string& path, const cv::Mat& image) {
  std::vector<uint8_t> bytes;
  if (!cv::imencode(".png", image, bytes)) throw IoError(path + ": PNG encoding failed");
  io::WriteFileAtomic(path, bytes);
}

}  // namespace ness
