// SPDX-License-Identifier: MIT
// ness.Detector and ness.Detection (ness/detector.hpp; docs/python.md, section "Detector"): the
// keyword arguments mirror DetectorOptions and its validation (ValueError), detect() and
// detect_batch() run with the GIL released, one call at a time per Detector (a lock: a shared
// Detector is safe, its calls are serialised; one Detector per thread runs in parallel).
#include "ness/detector.hpp"

#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <memory>
#include <mutex>
#include <optional>

#include "ness/error.hpp"

#include "python/src/arrays.hpp"
#include "python/src/bindings.hpp"

namespace ness::python {

namespace {

// The arrays are NumPy objects made once, so every attribute access returns the same array.
struct PyDetection {
  nb::object keypoints, scores, base_scores, stability, ness;
  int width = 0, height = 0;
  nb::object score_map = nb::none(), ness_map = nb::none();
};

// Needs the GIL (makes NumPy arrays).
PyDetection ToPython(Detection&& d) {
  const size_t n = d.keypoints.size();
  std::vector<float> xy(2 * n), scores(n), base(n), stability(n), ness(n);
  for (size_t i = 0; i < n; ++i) {
    const Keypoint& k = d.keypoints[i];
    const cv::Point2f p = ToOpenCvPoint(k);  // hloc's convention, as the hdf5 output
    xy[2 * i] = p.x;
    xy[2 * i + 1] = p.y;
    scores[i] = k.score;
    base[i] = k.base_score;
    stability[i] = k.stability;
    ness[i] = k.ness;
  }
  PyDetection out;
  out.keypoints = nb::cast(ToArray(std::move(xy), {n, 2}));
  out.scores = nb::cast(ToArray(std::move(scores), {n}));
  out.base_scores = nb::cast(ToArray(std::move(base), {n}));
  out.stability = nb::cast(ToArray(std::move(stability), {n}));
  out.ness = nb::cast(ToArray(std::move(ness), {n}));
  out.width = d.width;
  out.height = d.height;
  if (!d.score_map.empty()) out.score_map = nb::cast(MatToArray(d.score_map));
  if (!d.ness_map.empty()) out.ness_map = nb::cast(MatToArray(d.ness_map));
  return out;
}

class PyDetector {
 public:
  explicit PyDetector(const DetectorOptions& options) : detector_(Detector::Create(options)) {}

  PyDetection Detect(const InArray& image, bool return_maps) {
    const ImageView view = ViewImage(image, "image");
    Detection d;
    {
      nb::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      d = detector_->Detect(ToApiImage(view), DetectOptions{return_maps});
    }
    return ToPython(std::move(d));
  }

  std::vector<PyDetection> DetectBatch(const std::vector<InArray>& images, bool return_maps) {
    std::vector<ImageView> views;
    for (size_t i = 0; i < images.size(); ++i)
      views.push_back(ViewImage(images[i], "images[" + std::to_string(i) + "]"));
    std::vector<Detection> ds;
    {
      nb::gil_scoped_release release;
      std::vector<cv::Mat> mats;
      for (const ImageView& v : views) mats.push_back(ToApiImage(v));
      std::lock_guard<std::mutex> lock(mutex_);
      ds = detector_->DetectBatch(mats, DetectOptions{return_maps});
    }
    std::vector<PyDetection> out;
    for (Detection& d : ds) out.push_back(ToPython(std::move(d)));
    return out;
  }

  nb::dict Timings() {
    std::lock_guard<std::mutex> lock(mutex_);
    const DetectTimings t = detector_->last_timings();
    nb::dict d;
    d["upload_ms"] = t.upload_ms;
    d["grey_ms"] = t.grey_ms;
    d["score_ms"] = t.score_ms;
    d["nms_ms"] = t.nms_ms;
    d["select_ms"] = t.select_ms;
    d["subpixel_ms"] = t.subpixel_ms;
    d["stability_ms"] = t.stability_ms;
    d["total_ms"] = t.total_ms;
    d["num_candidates"] = t.num_candidates;
    d["num_salient"] = t.num_salient;
    return d;
  }

  const DetectorOptions& options() const { return detector_->options(); }
  const DeviceInfo& device() const { return detector_->device(); }

 private:
  std::unique_ptr<Detector> detector_;
  std::mutex mutex_;
};

SubpixelOutlier ParseOutlier(const std::string& name) {
  if (name == "clamp") return SubpixelOutlier::kClamp;
  if (name == "keep") return SubpixelOutlier::kKeep;
  if (name == "discard") return SubpixelOutlier::kDiscard;
  throw InvalidArgument("Unknown subpixel_outlier '" + name + "'; valid: clamp, keep, discard");
}

// subpixel: "newton", "tensor", "none" or None.
void ApplySubpixel(const std::optional<std::string>& name, DetectorOptions* o) {
  o->subpixel = name && *name != "none";
  if (!name || *name == "none" || *name == "newton") return;
  if (*name != "tensor")
    throw InvalidArgument("Unknown subpixel '" + *name + "'; valid: newton, tensor, none");
  o->subpixel_method = SubpixelMethod::kTensor;
}

std::string OutlierName(SubpixelOutlier o) {
  return o == SubpixelOutlier::kClamp ? "clamp" : o == SubpixelOutlier::kKeep ? "keep" : "discard";
}

}  // namespace

void BindDetector(nb::module_& m) {
  nb::class_<PyDetection>(m,
                          "Detection",
                          "The keypoints of one image, best first (hloc's convention: pixel "
                          "centres at integer coordinates, as ness extract's hdf5 output).")
      .def_ro("keypoints", &PyDetection::keypoints, "N x 2 float32 (x, y).")
      .def_ro("scores",
              &PyDetection::scores,
              "N float32: the ranking value (exp(-NeSS) for ness-st, exp(-lambda) for ss-st, RS "
              "for rs-st, the base score otherwise).")
      .def_ro("base_scores", &PyDetection::base_scores, "N float32: the base score S.")
      .def_ro("stability",
              &PyDetection::stability,
              "N float32: lambda (ss-st / rs-st), NaN for the other detectors.")
      .def_ro("ness", &PyDetection::ness, "N float32: the NeSS value (ness-st), else NaN.")
      .def_ro("width", &PyDetection::width)
      .def_ro("height", &PyDetection::height)
      .def_ro("score_map",
              &PyDetection::score_map,
              "H x W float32 base score map with return_maps=True, else None.")
      .def_ro("ness_map",
              &PyDetection::ness_map,
              "H x W float32 NeSS map (ness-st, return_maps=True), else None.")
      .def_prop_ro(
          "image_size",
          [](const PyDetection& d) { return nb::make_tuple(d.width, d.height); },
          "(width, height), as the hdf5 output's image_size.")
      .def("__len__", [](const PyDetection& d) { return nb::len(d.keypoints); })
      .def("__repr__", [](const PyDetection& d) {
        return "<ness.Detection " + std::to_string(nb::len(d.keypoints)) + " keypoints, " +
               std::to_string(d.width) + " x " + std::to_string(d.height) + ">";
      });

  nb::class_<PyDetector>(m,
                         "Detector",
                         "A keypoint detector on one OpenCL device (ness::Detector). Create once, "
                         "reuse for many images.")
      .def(
          "__init__",
          [](PyDetector* self,
             const std::string& detector,
             int num_keypoints,
             const std::optional<std::string>& model,
             const std::optional<std::string>& subpixel,
             const std::optional<std::string>& device,
             int nms_size,
             float score_threshold,
             int border,
             const std::string& subpixel_outlier,
             float subpixel_min_det,
             float subpixel_min_rel_det,
             float harris_k,
             float stability_saliency_threshold,
             float ness_saliency_threshold,
             int num_homographies,
             uint64_t stability_seed,
             bool select_on_device,
             const std::optional<std::string>& kernel_dir,
             long long device_memory_limit_bytes) {
            DetectorOptions o;
            o.kind = ParseDetectorKind(detector);
            o.num_keypoints = num_keypoints;
            if (o.kind == DetectorKind::kNessSt) {
              o.model_path = ResolveModelPath(model);
            } else if (model) {
              throw InvalidArgument("model is for detector='ness-st' only (detector='" + detector +
                                    "')");
            }
            ApplySubpixel(subpixel, &o);
            o.device = MakeDeviceOptions(device, kernel_dir);
            o.nms_size = nms_size;
            o.score_threshold = score_threshold;
            o.border = border;
            o.subpixel_outlier = ParseOutlier(subpixel_outlier);
            o.subpixel_min_det = subpixel_min_det;
            o.subpixel_min_rel_det = subpixel_min_rel_det;
            o.harris_k = harris_k;
            o.stability_saliency_threshold = stability_saliency_threshold;
            o.ness_saliency_threshold = ness_saliency_threshold;
            o.stability.num_homographies = num_homographies;
            o.stability.seed = stability_seed;
            o.select_on_device = select_on_device;
            o.device_memory_limit_bytes = device_memory_limit_bytes;
            std::string error;
            if (!o.Check(&error)) throw InvalidArgument(error);
            nb::gil_scoped_release release;  // kernel builds and model loading
            new (self) PyDetector(o);
          },
          nb::arg("detector") = "ness-st",
          nb::arg("num_keypoints") = 2048,
          nb::arg("model") = nb::none(),
          nb::arg("subpixel").none() = "newton",
          nb::arg("device") = nb::none(),
          nb::kw_only(),
          nb::arg("nms_size") = 5,
          nb::arg("score_threshold") = 0.0f,
          nb::arg("border") = 2,
          nb::arg("subpixel_outlier") = "clamp",
          nb::arg("subpixel_min_det") = 0.0f,
          nb::arg("subpixel_min_rel_det") = 1e-3f,
          nb::arg("harris_k") = 0.04f,
          nb::arg("stability_saliency_threshold") = 0.003f,
          nb::arg("ness_saliency_threshold") = 0.0f,
          nb::arg("num_homographies") = 100,
          nb::arg("stability_seed") = 0,
          nb::arg("select_on_device") = false,
          nb::arg("kernel_dir") = nb::none(),
          nb::arg("device_memory_limit_bytes") = 0,
          "See docs/python.md. detector: shi-tomasi, harris, doh, log, ss-st, rs-st or ness-st. "
          "model: the NeSS-ST safetensors file (None: $NESS_MODEL, else the shipped model). "
          "subpixel: newton, tensor or None. device: an index or a name substring (None: "
          "$NESS_DEVICE, else the default rule). The keyword-only options are those of "
          "ness::DetectorOptions. Raises ValueError on an invalid option, OSError on a bad model "
          "file, ness.DeviceError on device trouble.")
      .def("detect",
           &PyDetector::Detect,
           nb::arg("image"),
           nb::arg("return_maps") = false,
           "Detects keypoints in an H x W (grey) or H x W x 3 (RGB) uint8 / float32 (in [0, 1]) "
           "C-contiguous array. return_maps: also the score map (and the NeSS map of ness-st). "
           "The GIL is released while the device works.")
      .def("detect_batch",
           &PyDetector::DetectBatch,
           nb::arg("images"),
           nb::arg("return_maps") = false,
           "detect() for a list of images, results identical to detect() on each; the device "
           "overlaps one image's upload with the previous image's selection.")
      .def("last_timings", &PyDetector::Timings, "Stage times (ms) of the last image detected.")
      .def_prop_ro("detector", [](const PyDetector& d) { return ToString(d.options().kind); })
      .def_prop_ro("num_keypoints", [](const PyDetector& d) { return d.options().num_keypoints; })
      .def_prop_ro("model",
                   [](const PyDetector& d) -> std::optional<std::string> {
                     if (d.options().kind != DetectorKind::kNessSt) return std::nullopt;
                     return d.options().model_path;
                   })
      .def_prop_ro("subpixel",
                   [](const PyDetector& d) -> std::optional<std::string> {
                     if (!d.options().subpixel) return std::nullopt;
                     return d.options().subpixel_method == SubpixelMethod::kTensor ? "tensor"
                                                                                   : "newton";
                   })
      .def_prop_ro("subpixel_outlier",
                   [](const PyDetector& d) { return OutlierName(d.options().subpixel_outlier); })
      .def_prop_ro("device", &PyDetector::device, "The DeviceInfo it runs on.")
      .def("__repr__", [](const PyDetector& d) {
        return "<ness.Detector " + ToString(d.options().kind) + ", " +
               std::to_string(d.options().num_keypoints) + " keypoints, on " + d.device().name +
               ">";
      });
}

}  // namespace ness::python
