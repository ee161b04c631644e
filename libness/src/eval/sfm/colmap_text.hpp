// SPDX-License-Identifier: MIT
// Internal: COLMAP's text sparse model (cameras.txt, images.txt, points3D.txt), read and
// written. Poses are world-to-camera (x_cam = R X + t) with R from the unit quaternion
// (qw, qx, qy, qz); pixel coordinates put the centre of the first pixel at (0.5, 0.5).
#pragma once

#include <cstdint>
#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ness::sfm {

struct TextCamera {
  uint32_t id = 0;
  std::string model;  // "PINHOLE", "SIMPLE_RADIAL", ...
  int width = 0, height = 0;
  std::vector<double> params;
};

struct TextImage {
  uint32_t id = 0;
  double q[4] = {1, 0, 0, 0};  // qw, qx, qy, qz
  cv::Vec3d t;
  uint32_t camera_id = 0;
  std::string name;
  int num_points2d = 0;   // observations listed on the image's second line
  cv::Matx33d R() const;  // from the normalised quaternion
  cv::Vec3d Centre() const { return -(R().t() * t); }
};

struct TextPoint {
  uint64_t id = 0;
  cv::Vec3d xyz;
  double error = 0;  // COLMAP's mean reprojection error of the track, pixels
  int track_length = 0;
};

struct TextModel {
  std::map<uint32_t, TextCamera> cameras;
  std::map<uint32_t, TextImage> images;
  std::vector<TextPoint> points;
};

// The number of parameters of a COLMAP camera model, or -1 for an unknown name.
int CameraModelParamCount(const std::string& model);
// COLMAP's numeric model id (SIMPLE_PINHOLE 0, PINHOLE 1, ...), or -1.
int CameraModelId(const std::string& model);

// Reads dir/cameras.txt and dir/images.txt (and dir/points3D.txt when it exists). Throws IoError
// naming the file and line on malformed content or a missing file.
TextModel ReadTextModel(const std::string& dir);
// Writes the three files (points3D.txt lists `points`, tracks omitted), each atomically.
void WriteTextModel(const std::string& dir, const TextModel& model);

// The unit quaternion (qw >= 0) of a rotation matrix.
void RotationToQuaternion(const cv::Matx33d& R, double q[4]);

}  // namespace ness::sfm
