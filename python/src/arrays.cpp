// SPDX-License-Identifier: MIT
// NumPy <-> OpenCV conversion of the extension: checks with the caller's words, zero-copy views.
#include "python/src/arrays.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "ness/error.hpp"

namespace ness::python {

namespace {

std::string ShapeText(const InArray& a) {
  std::string s = "(";
  for (size_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

std::string DtypeText(nb::dlpack::dtype t) {
  const char* kind = t.code == uint8_t(nb::dlpack::dtype_code::Int)       ? "int"
                     : t.code == uint8_t(nb::dlpack::dtype_code::UInt)    ? "uint"
                     : t.code == uint8_t(nb::dlpack::dtype_code::Float)   ? "float"
                     : t.code == uint8_t(nb::dlpack::dtype_code::Bool)    ? "bool"
                     : t.code == uint8_t(nb::dlpack::dtype_code::Complex) ? "complex"
                                                                          : "other";
  return std::string(kind) + std::to_string(t.bits);
}

// C order: the last axis has stride 1, each other axis the product of the later extents (an
// array without elements is contiguous whatever its strides).
bool IsCContiguous(const InArray& a) {
  if (a.size() == 0) return true;
  int64_t expected = 1;
  for (size_t i = a.ndim(); i-- > 0;) {
    if (a.shape(i) != 1 && a.stride(i) != expected) return false;
    expected *= static_cast<int64_t>(a.shape(i));
  }
  return true;
}

}  // namespace

ImageView ViewImage(const InArray& a, const std::string& what) {
  const std::string prefix = what + ": ";
  if (a.ndim() != 2 && a.ndim() != 3)
    throw InvalidArgument(prefix + "expected an H x W (grey) or H x W x 3 (RGB) array, got " +
                          std::to_string(a.ndim()) + " dimensions " + ShapeText(a));
  const size_t channels = a.ndim() == 3 ? a.shape(2) : 1;
  if (channels != 1 && channels != 3 && channels != 4)
    throw InvalidArgument(prefix + "expected 1, 3 (RGB) or 4 (RGBA) channels, got shape " +
                          ShapeText(a));
  if (a.shape(0) == 0 || a.shape(1) == 0)
    throw InvalidArgument(prefix + "the image is empty, shape " + ShapeText(a));
  if (a.shape(0) > size_t(1) << 30 || a.shape(1) > size_t(1) << 30)
    throw InvalidArgument(prefix + "the image is too large, shape " + ShapeText(a));
  int depth = -1;
  if (a.dtype() == nb::dtype<uint8_t>()) depth = CV_8U;
  if (a.dtype() == nb::dtype<uint16_t>()) depth = CV_16U;
  if (a.dtype() == nb::dtype<float>()) depth = CV_32F;
  if (depth < 0)
    throw InvalidArgument(prefix + "expected dtype uint8, uint16 or float32 (in [0, 1]), got " +
                          DtypeText(a.dtype()) + " (convert with .astype(np.float32) / 255)");
  if (!IsCContiguous(a))
    throw InvalidArgument(prefix + "the array is not C-contiguous, shape " + ShapeText(a) +
                          " (pass np.ascontiguousarray(image))");
  ImageView view;
  view.mat = cv::Mat(static_cast<int>(a.shape(0)),
                     static_cast<int>(a.shape(1)),
                     CV_MAKETYPE(depth, static_cast<int>(channels)),
                     const_cast<void*>(a.data()));
  view.rgb = channels > 1;
  return view;
}

cv::Mat ToApiImage(const ImageView& view) {
  if (!view.rgb) return view.mat;
  cv::Mat bgr;
  cv::cvtColor(view.mat, bgr, view.mat.channels() == 3 ? cv::COLOR_RGB2BGR : cv::COLOR_RGBA2BGRA);
  return bgr;
}

std::vector<Keypoint> ReadKeypoints(const InArray& a) {
  if (a.ndim() != 2 || a.shape(1) != 2)
    throw InvalidArgument("keypoints: expected an N x 2 array of (x, y), got shape " +
                          ShapeText(a));
  const bool f32 = a.dtype() == nb::dtype<float>();
  if (!f32 && a.dtype() != nb::dtype<double>())
    throw InvalidArgument("keypoints: expected dtype float32 or float64, got " +
                          DtypeText(a.dtype()));
  if (!IsCContiguous(a))
    throw InvalidArgument("keypoints: the array is not C-contiguous (pass np.ascontiguousarray)");
  std::vector<Keypoint> keypoints(a.shape(0));
  for (size_t i = 0; i < keypoints.size(); ++i) {
    const double x = f32 ? static_cast<const float*>(a.data())[2 * i]
                         : static_cast<const double*>(a.data())[2 * i];
    const double y = f32 ? static_cast<const float*>(a.data())[2 * i + 1]
                         : static_cast<const double*>(a.data())[2 * i + 1];
    if (!std::isfinite(x) || !std::isfinite(y))
      throw InvalidArgument("keypoints: row " + std::to_string(i) + " is not finite");
    // hloc's convention -> ness's (include/ness/keypoint.hpp): pixel centres at i + 0.5.
    keypoints[i].x = static_cast<float>(x + 0.5);
    keypoints[i].y = static_cast<float>(y + 0.5);
  }
  return keypoints;
}

FloatArray ToArray(std::vector<float>&& values, std::vector<size_t> shape) {
  if (values.empty()) values.reserve(1);  // a valid pointer for a 0-element array
  auto* owned = new std::vector<float>(std::move(values));
  nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<std::vector<float>*>(p); });
  return FloatArray(owned->data(), shape.size(), shape.data(), owner);
}

FloatArray MatToArray(const cv::Mat& mat) {
  cv::Mat continuous = mat.isContinuous() ? mat : mat.clone();
  if (continuous.type() != CV_32FC1) continuous.convertTo(continuous, CV_32F);
  auto* owned = new cv::Mat(continuous);  // shares the buffer (reference count)
  nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<cv::Mat*>(p); });
  const size_t shape[2] = {size_t(owned->rows), size_t(owned->cols)};
  return FloatArray(owned->ptr<float>(), 2, shape, owner);
}

}  // namespace ness::python
