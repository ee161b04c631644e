// SPDX-License-Identifier: MIT
// ness.NessModel (ness/ness_model.hpp; docs/algorithm.md section 6): the NeSS map of an image,
// and the model NeSS-ST uses when none is given (the package's copy of models/ness-st.safetensors).
#include "ness/ness_model.hpp"

#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <mutex>

#include "ness/error.hpp"

#include "python/src/arrays.hpp"
#include "python/src/bindings.hpp"

namespace ness::python {

namespace {

std::string g_package_model;  // set once at import (ness/__init__.py), read with the GIL held

class PyNessModel {
 public:
  PyNessModel(const std::string& path, const DeviceOptions& device)
      : model_(NessModel::Load(path, device)) {}

  FloatArray Compute(const InArray& image) {
    const ImageView view = ViewImage(image, "image");
    cv::Mat map;
    {
      nb::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      map = model_->ComputeMap(ToApiImage(view));
    }
    return MatToArray(map);
  }

  const NessModel& model() const { return *model_; }

 private:
  std::unique_ptr<NessModel> model_;
  std::mutex mutex_;
};

}  // namespace

std::string ResolveModelPath(const std::optional<std::string>& model) {
  if (model) return *model;
  const char* env = std::getenv("NESS_MODEL");
  if ((env == nullptr || *env == '\0') && !g_package_model.empty() &&
      std::filesystem::exists(g_package_model))
    return g_package_model;
  return DefaultModelPath();  // $NESS_MODEL, the source tree's copy, the installed one
}

void BindNessModel(nb::module_& m) {
  m.def(
      "_set_package_model",
      [](const std::string& path) { g_package_model = path; },
      nb::arg("path"));
  m.def(
      "default_model_path",
      []() { return ResolveModelPath(std::nullopt); },
      "The NeSS-ST model used when none is given: $NESS_MODEL, else the package's copy of the "
      "shipped model. Raises OSError when none exists.");
  nb::class_<PyNessModel>(m, "NessModel", "The NeSS regressor (U-Net) of NeSS-ST.")
      .def(
          "__init__",
          [](PyNessModel* self,
             const std::optional<std::string>& model,
             const std::optional<std::string>& device,
             const std::optional<std::string>& kernel_dir) {
            const std::string path = ResolveModelPath(model);
            const DeviceOptions d = MakeDeviceOptions(device, kernel_dir);
            nb::gil_scoped_release release;
            new (self) PyNessModel(path, d);
          },
          nb::arg("model") = nb::none(),
          nb::arg("device") = nb::none(),
          nb::kw_only(),
          nb::arg("kernel_dir") = nb::none(),
          "Loads a safetensors model (a `ness train` checkpoint loads too); None: the default "
          "model. Raises OSError on a missing or malformed file.")
      .def("compute",
           &PyNessModel::Compute,
           nb::arg("image"),
           "The NeSS map, H x W float32 in [0, 32] (smaller = more stable), of an image as "
           "Detector.detect takes.")
      .def_prop_ro("path", [](const PyNessModel& m) { return m.model().path(); })
      .def_prop_ro("architecture", [](const PyNessModel& m) { return m.model().architecture(); })
      .def_prop_ro("parameter_count",
                   [](const PyNessModel& m) { return m.model().parameter_count(); })
      .def_prop_ro("device", [](const PyNessModel& m) { return m.model().device(); });
}

}  // namespace ness::python
