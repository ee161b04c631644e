// SPDX-License-Identifier: MIT
// ness.StabilityScorer (ness/stability.hpp; docs/algorithm.md section 5): lambda and RS at given
// keypoints, each at its integer pixel, with one set of homographies drawn at creation, as
// `ness extract --with-stability` does (the values do not depend on the order of the images).
#include "ness/stability.hpp"

#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <memory>
#include <mutex>

#include "ness/error.hpp"

#include "python/src/arrays.hpp"
#include "python/src/bindings.hpp"

namespace ness::python {

namespace {

class PyStabilityScorer {
 public:
  PyStabilityScorer(const StabilityOptions& options, const DeviceOptions& device)
      : scorer_(StabilityScorer::Create(options, device)),
        homographies_(HomographySampler(options).Sample()) {}

  nb::tuple Compute(const InArray& image, const InArray& keypoints) {
    const ImageView view = ViewImage(image, "image");
    std::vector<Keypoint> points = ReadKeypoints(keypoints);
    std::vector<float> repeatability;
    {
      nb::gil_scoped_release release;
      const cv::Mat api_image = ToApiImage(view);
      std::lock_guard<std::mutex> lock(mutex_);
      repeatability = AnnotateStability(*scorer_, api_image, &points, &homographies_);
    }
    std::vector<float> lambda(points.size());
    for (size_t i = 0; i < points.size(); ++i) lambda[i] = points[i].stability;
    const size_t n = points.size();
    return nb::make_tuple(ToArray(std::move(lambda), {n}), ToArray(std::move(repeatability), {n}));
  }

  const StabilityOptions& options() const { return scorer_->options(); }
  const DeviceInfo& device() const { return scorer_->device(); }

 private:
  std::unique_ptr<StabilityScorer> scorer_;
  std::vector<Homography> homographies_;
  std::mutex mutex_;
};

}  // namespace

void BindStability(nb::module_& m) {
  nb::class_<PyStabilityScorer>(m,
                                "StabilityScorer",
                                "The stability score lambda (pixels^2, smaller = more stable) "
                                "and the repeatability RS of keypoints (ness::StabilityScorer).")
      .def(
          "__init__",
          [](PyStabilityScorer* self,
             int num_homographies,
             uint64_t seed,
             int nms_size,
             int border,
             double scale_factor,
             float repeat_epsilon,
             const std::optional<std::string>& device,
             const std::optional<std::string>& kernel_dir) {
            StabilityOptions o;
            o.num_homographies = num_homographies;
            o.seed = seed;
            o.nms_size = nms_size;
            o.border = border;
            o.scale_factor = scale_factor;
            o.repeat_epsilon = repeat_epsilon;
            std::string error;
            if (!o.Check(&error)) throw InvalidArgument(error);
            const DeviceOptions d = MakeDeviceOptions(device, kernel_dir);
            nb::gil_scoped_release release;
            new (self) PyStabilityScorer(o, d);
          },
          nb::arg("num_homographies") = 100,
          nb::arg("seed") = 0,
          nb::kw_only(),
          nb::arg("nms_size") = 5,
          nb::arg("border") = 2,
          nb::arg("scale_factor") = 2.0,
          nb::arg("repeat_epsilon") = 0.5f,
          nb::arg("device") = nb::none(),
          nb::arg("kernel_dir") = nb::none(),
          "m = num_homographies homographies drawn once from seed (std::mt19937_64), used for "
          "every image. The defaults are the paper's and `ness extract --with-stability`'s.")
      .def("compute",
           &PyStabilityScorer::Compute,
           nb::arg("image"),
           nb::arg("keypoints"),
           "(lambda, repeatability), N float32 each, for N x 2 keypoints in hloc's convention "
           "(each at its integer pixel, the nearest pixel centre) of an image as Detector.detect "
           "takes. The GIL is released while the device works.")
      .def_prop_ro("num_homographies",
                   [](const PyStabilityScorer& s) { return s.options().num_homographies; })
      .def_prop_ro("device", &PyStabilityScorer::device);
}

}  // namespace ness::python
