// SPDX-License-Identifier: MIT
// ness.describe (ness/descriptor.hpp ComputeDescriptors): SIFT / RootSIFT at given keypoints,
// the descriptors `ness extract --descriptor` writes (transposed: one row per keypoint here).
#include <nanobind/stl/string.h>

#include "ness/descriptor.hpp"
#include "ness/error.hpp"

#include "python/src/arrays.hpp"
#include "python/src/bindings.hpp"

namespace ness::python {

void BindDescriptors(nb::module_& m) {
  m.def(
      "describe",
      [](const InArray& image,
         const InArray& keypoints,
         const std::string& descriptor,
         float keypoint_size) {
        DescriptorOptions options;
        options.kind = ParseDescriptorKind(descriptor);
        if (options.kind == DescriptorKind::kNone)
          throw InvalidArgument(
              "describe: descriptor 'none' describes nothing; use sift or "
              "rootsift");
        options.keypoint_size = keypoint_size;
        std::string error;
        if (!options.Check(&error)) throw InvalidArgument(error);
        const ImageView view = ViewImage(image, "image");
        const std::vector<Keypoint> points = ReadKeypoints(keypoints);
        cv::Mat rows;
        {
          nb::gil_scoped_release release;
          rows = ComputeDescriptors(ToApiImage(view), points, options);
        }
        if (rows.empty()) rows = cv::Mat(0, DescriptorSize(options.kind), CV_32F);
        const size_t n = size_t(rows.rows), d = size_t(rows.cols);
        std::vector<float> values(n * d);
        for (size_t i = 0; i < n; ++i)
          std::copy_n(rows.ptr<float>(int(i)), d, values.begin() + std::ptrdiff_t(i * d));
        return ToArray(std::move(values), {n, d});
      },
      nb::arg("image"),
      nb::arg("keypoints"),
      nb::arg("descriptor") = "rootsift",
      nb::arg("keypoint_size") = 8.0f,
      "N x 128 float32 descriptors (\"sift\": OpenCV's values in [0, 512); \"rootsift\": unit "
      "L2 norm) of an image (as Detector.detect takes) at N x 2 keypoints in hloc's convention, "
      "upright, cv::KeyPoint::size = keypoint_size pixels (ness extract --descriptor-size).");
}

}  // namespace ness::python
