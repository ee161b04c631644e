// SPDX-License-Identifier: MIT
// NumPy arrays in and out of the extension (docs/python.md, section "Arrays"): images as cv::Mat
// views of the caller's memory, keypoints in hloc's convention, and results handed to NumPy
// without a copy (the array owns the C++ buffer).
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "ness/keypoint.hpp"

namespace ness::python {

namespace nb = nanobind;

// Any CPU array (read-only ones too); checked by the functions below.
using InArray = nb::ndarray<nb::ro, nb::device::cpu>;
using FloatArray = nb::ndarray<nb::numpy, float>;

// An image array: H x W (grey), H x W x 1, H x W x 3 (RGB) or H x W x 4 (RGBA); uint8, uint16
// or float32 (in [0, 1]); C-contiguous; H, W >= 1. Throws InvalidArgument naming `what` and the
// problem otherwise. Call with the GIL held; the view stays valid while the array lives.
struct ImageView {
  cv::Mat mat;       // over the array's memory (no copy), channels in the array's order
  bool rgb = false;  // 3 or 4 channels: RGB(A), to be reordered for the C++ API (BGR(A))
};
ImageView ViewImage(const InArray& array, const std::string& what);

// The image the C++ API takes (BGR(A) for colour). Grey: the view itself (the upload stages it).
// Colour: one reordered copy, owned, which the upload then uses as it is, so each path copies the
// pixels once. Needs no GIL.
cv::Mat ToApiImage(const ImageView& view);

// N x 2 float32 or float64 keypoints (x, y) in hloc's convention (pixel centres at integer
// coordinates, as OpenCV), C-contiguous; N may be 0. Returned in ness's convention (+0.5).
std::vector<Keypoint> ReadKeypoints(const InArray& array);

// Owned float32 arrays for NumPy (call with the GIL held).
FloatArray ToArray(std::vector<float>&& values, std::vector<size_t> shape);
// Shares the Mat's buffer (CV_32FC1, continuous) with the NumPy array.
FloatArray MatToArray(const cv::Mat& mat);

}  // namespace ness::python
