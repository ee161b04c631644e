// SPDX-License-Identifier: MIT
// Launcher of kernels/stability/stability.cl (docs/algorithm.md section 5). The
// keypoint-independent part of each homography (the back-projected sample grid, its bilinear
// weights, the sub-pixel offset of the warped centre and the displacement H^-1 l - c of each of the
// NMS^2 possible re-detections) is computed on the host in double: since keypoints sit at pixel
// centres, the keypoint only translates the grid by whole pixels. The device does the per-keypoint
// work.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "host/buffer.hpp"
#include "host/launch/launch_util.hpp"
#include "host/runtime.hpp"

namespace ness::host {

// Patch geometry: p = nms + 2 border; ps the homography frame (odd); the homographies map the
// ps x ps frame, whose centre c = (ps // 2 + 0.5, ps // 2 + 0.5) stands for the keypoint.
struct StabilityGeometry {
  int nms = 5;
  int border = 2;
  int ps = 19;
  int patch() const { return nms + 2 * border; }
};

// Per-homography tables (float, from double), j < m, Q = p + 1.
struct StabilityTables {
  int num_homographies = 0;
  int radius = 0;                    // window radius R: every sample lies within R - 1 pixels
  std::vector<int32_t> offsets;      // [j][Q*Q]: (y0 * (2R+1) + x0) of the top-left tap
  std::vector<cl_float4> weights;    // [j][Q*Q]: taps (x0,y0), (x0+1,y0), (x0,y0+1), (x0+1,y0+1)
  std::vector<cl_float2> fractions;  // [j]: stage-2 interpolation weight along x and y, in [0,1)
  std::vector<cl_float4> displacements;  // [j][nms*nms]: (ex, ey, |e|_inf <= eps, 0)
};

// Builds the tables. Throws InvalidArgument when a homography is singular or not finite, or
// moves the sampled grid beyond 64 pixels from the keypoint.
StabilityTables BuildStabilityTables(const std::vector<cv::Matx33d>& homographies,
                                     const StabilityGeometry& geometry,
                                     double repeat_epsilon);

// One keypoint: the image it belongs to and its integer pixel (col, row) inside that image.
struct StabilityKeypoint {
  int image = 0;
  int col = 0;
  int row = 0;
};

struct StabilityOutput {
  std::vector<float> lambda;         // [keypoint]
  std::vector<float> repeatability;  // [keypoint]
  // With debug: argmax index (row-major in the central window) [keypoint][j] and the resampled
  // p x p patches [keypoint][j][t][s].
  std::vector<uint8_t> argmax;
  std::vector<float> patches;
};

struct StabilityLaunchConfig {
  int vec = 0;                     // lanes per work-item; 0: 16 on CPU devices, 1 otherwise
  int homographies_per_chunk = 0;  // 0: all on CPU devices, 4 otherwise
  bool debug = false;              // also return argmax indices and patches (tests)
  // Keypoints per launch at most (bounds device memory: about (2R+1)^2 * 4 bytes each, R the
  // tables' radius); more are processed in several launches with the same results.
  int max_keypoints_per_launch = 32768;
};

// Keeps programs and device buffers between runs. Not thread-safe (uses the runtime's queue).
class StabilityLauncher {
 public:
  StabilityLauncher(Runtime& runtime,
                    const StabilityGeometry& geometry,
                    const StabilityLaunchConfig& config = {});

  // images: CV_32FC1, continuous or not; keypoints inside their images. Every kernel launch
  // is recorded in `timer` when given.
  StabilityOutput Run(const std::vector<cv::Mat>& images,
                      const std::vector<StabilityKeypoint>& keypoints,
                      const StabilityTables& tables,
                      KernelTimer* timer = nullptr);

  int vec() const { return vec_; }

 private:
  template <typename T>
  void Ensure(DeviceBuffer<T>* buffer, size_t count);
  // Keypoints [begin, begin + count) of kp (images and tables already uploaded) into out.
  void RunBatch(const std::vector<cl_int4>& kp,
                int begin,
                int count,
                const StabilityTables& tables,
                KernelTimer* timer,
                StabilityOutput* out);

  Runtime& rt_;
  StabilityGeometry geometry_;
  StabilityLaunchConfig config_;
  int vec_ = 16;
  cl::Kernel extract_;
  cl::Kernel displacements_;
  cl::Kernel finalize_;
  DeviceBuffer<float> pixels_, windows_, partial_, lambda_, rs_, patches_;
  DeviceBuffer<cl_int4> images_, keypoints_;
  DeviceBuffer<int32_t> offsets_;
  DeviceBuffer<cl_float4> weights_, displacements_table_;
  DeviceBuffer<cl_float2> fractions_;
  DeviceBuffer<uint8_t> argmax_;
};

}  // namespace ness::host
