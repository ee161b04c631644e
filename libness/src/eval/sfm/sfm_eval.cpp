// SPDX-License-Identifier: MIT
// `ness eval sfm` (ness/eval/sfm_eval.hpp): features -> COLMAP import, matching and mapping ->
// the largest model scored against the reference cameras. Every COLMAP step logs to
// <work>/<scene>/<method>/colmap.log; a failing step is an IoError quoting the log's tail.
#include "ness/eval/sfm_eval.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "ness/error.hpp"
#include "ness/feature_io.hpp"

#include "base/util/check_options.hpp"
#include "libness/src/eval/sfm/colmap_database.hpp"
#include "libness/src/eval/sfm/colmap_text.hpp"
#include "libness/src/eval/sfm/pose_alignment.hpp"
#include "libness/src/eval/sfm/process.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;
constexpr const char* kColmapSift = "colmap-sift";

double Seconds(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The folder holding a scene's reference cameras.txt + images.txt, or "" when none.
std::string ReferenceModelDir(const fs::path& scene) {
  for (const fs::path& d :
       {scene / "sparse", scene / "sparse" / "0", scene / "dslr_calibration_undistorted", scene}) {
    std::error_code ec;
    if (fs::is_regular_file(d / "cameras.txt", ec) && fs::is_regular_file(d / "images.txt", ec))
      return d.string();
  }
  return "";
}

bool IsScene(const fs::path& dir) {
  std::error_code ec;
  return fs::is_directory(dir / "images", ec) && !ReferenceModelDir(dir).empty();
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  double m = v[mid];
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + mid));
  return m;
}

double Max(const std::vector<double>& v) {
  return v.empty() ? std::nan("") : *std::max_element(v.begin(), v.end());
}

struct SceneScore {
  std::string name;
  int num_images = 0;  // in the reference
  bool has_model = false;
  int num_models = 0;
  std::map<std::string, double> metrics;
  double extract_s = 0, match_s = 0, map_s = 0;
};

class ColmapRunner {
 public:
  ColmapRunner(const SfmEvalOptions& o, std::string log) : o_(o), log_(std::move(log)) {}
  // Runs `colmap step args...`. A non-zero exit throws IoError quoting the log, unless the log's
  // tail holds `tolerated` (an expected outcome such as "no model"): then returns false.
  bool Run(const std::string& step,
           std::vector<std::string> args,
           const std::string& tolerated = "") const {
    args.insert(args.begin(), {o_.colmap, step});
    const int rc = sfm::RunProcess(args, log_);
    if (rc == 0) return true;
    const std::string tail = sfm::TailOfFile(log_, 12);
    if (!tolerated.empty() && tail.find(tolerated) != std::string::npos) return false;
    throw IoError("colmap " + step + " failed (exit status " + std::to_string(rc) + "; log '" +
                  log_ + "'):\n" + tail);
  }
  std::string Threads() const { return std::to_string(o_.num_threads > 0 ? o_.num_threads : -1); }

 private:
  const SfmEvalOptions& o_;
  std::string log_;
};

SceneScore EvaluateScene(const fs::path& scene,
                         const SfmEvalOptions& o,
                         const std::string& method_tag,
                         FeatureExtractor* extractor) {
  SceneScore score;
  score.name = scene.filename().string();
  auto say = [&](const std::string& what) {
    if (o.progress) o.progress(score.name + ": " + what);
  };
  const sfm::TextModel ref = sfm::ReadTextModel(ReferenceModelDir(scene));
  if (ref.images.size() < 2)
    throw IoError(ReferenceModelDir(scene) + "/images.txt: a scene needs at least 2 images");
  score.num_images = static_cast<int>(ref.images.size());
  std::map<std::string, sfm::TextCamera> camera_of;
  std::map<std::string, sfm::Camera> ref_camera;
  for (const auto& [id, im] : ref.images) {
    camera_of[im.name] = ref.cameras.at(im.camera_id);
    ref_camera[im.name] = {im.R(), im.Centre()};
  }
  const fs::path images = scene / "images";
  const fs::path work = fs::path(o.work_dir) / score.name / method_tag;
  std::error_code ec;
  fs::remove_all(work, ec);
  fs::create_directories(work, ec);
  if (ec) throw IoError(work.string() + ": cannot create: " + ec.message());
  const std::string log = (work / "colmap.log").string();
  std::ofstream(log).close();
  const ColmapRunner colmap(o, log);
  const std::string db = (work / "database.db").string();
  const std::string list = (work / "image_list.txt").string();
  {
    std::ofstream l(list);
    for (const auto& [name, cam] : camera_of) l << name << '\n';
    if (!l) throw IoError("cannot write '" + list + "'");
  }
  const std::vector<std::string> common = {"--database_path",
                                           db,
                                           "--image_path",
                                           images.string(),
                                           "--image_list_path",
                                           list,
                                           "--ImageReader.camera_model",
                                           "PINHOLE"};
  auto t0 = std::chrono::steady_clock::now();
  say("features");
  if (!extractor) {
    std::vector<std::string> args = common;
    args.insert(args.end(),
                {"--SiftExtraction.use_gpu",
                 "0",
                 "--SiftExtraction.num_threads",
                 colmap.Threads(),
                 "--SiftExtraction.max_num_features",
                 std::to_string(o.features.num_keypoints)});
    colmap.Run("feature_extractor", args);
  } else {
    const fs::path features = work / "features";
    FeatureWriterOptions wo;
    wo.format = FeatureFormat::kColmap;
    wo.output = features.string();
    auto writer = FeatureWriter::Create(wo);
    for (const auto& [name, cam] : camera_of) {
      const std::string path = (images / name).string();
      const cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
      if (image.empty()) throw IoError(path + ": cannot read image");
      const Features f = extractor->Extract(image);
      ImageFeatures out;
      out.name = name;
      out.width = f.width;
      out.height = f.height;
      for (size_t i = 0; i < f.points.size(); ++i) {
        Keypoint k;
        k.x = f.points[i].x + 0.5f;  // OpenCV convention -> COLMAP's (first centre at 0.5)
        k.y = f.points[i].y + 0.5f;
        k.score = f.scores[i];
        out.keypoints.push_back(k);
      }
      out.descriptors = f.descriptors;
      out.descriptor_kind = o.features.descriptor;
      out.keypoint_scale = o.features.patch_size / 2;
      writer->Write(out);
    }
    writer->Commit();
    std::vector<std::string> args = common;
    args.insert(args.end(), {"--import_path", features.string()});
    colmap.Run("feature_importer", args);
  }
  sfm::SetImageCameras(db, camera_of);
  score.extract_s = Seconds(t0);

  t0 = std::chrono::steady_clock::now();
  say("matching");
  colmap.Run("exhaustive_matcher",
             {"--database_path",
              db,
              "--random_seed",
              std::to_string(o.random_seed),
              "--SiftMatching.use_gpu",
              "0",
              "--SiftMatching.num_threads",
              colmap.Threads(),
              "--SiftMatching.max_ratio",
              std::to_string(o.max_ratio),
              "--SiftMatching.max_distance",
              std::to_string(o.max_distance),
              "--SiftMatching.cross_check",
              o.cross_check ? "1" : "0"});
  score.match_s = Seconds(t0);

  t0 = std::chrono::steady_clock::now();
  say("mapping");
  const fs::path sparse = work / "sparse";
  fs::create_directories(sparse);
  const bool mapped = colmap.Run("mapper",
                                 {"--database_path",
                                  db,
                                  "--image_path",
                                  images.string(),
                                  "--output_path",
                                  sparse.string(),
                                  "--random_seed",
                                  std::to_string(o.random_seed),
                                  "--Mapper.num_threads",
                                  colmap.Threads(),
                                  "--Mapper.ba_refine_focal_length",
                                  "0",
                                  "--Mapper.ba_refine_principal_point",
                                  "0",
                                  "--Mapper.ba_refine_extra_params",
                                  "0"},
                                 "failed to create sparse model");
  score.map_s = Seconds(t0);
  if (!mapped) say("COLMAP found no initial image pair");

  // The largest model (most registered images; then most points).
  sfm::TextModel best;
  std::vector<fs::path> models;
  for (const auto& e : fs::directory_iterator(sparse)) {
    if (e.is_directory()) models.push_back(e.path());
  }
  std::sort(models.begin(), models.end());
  score.num_models = static_cast<int>(models.size());
  for (const auto& m : models) {
    const fs::path txt = work / "model_txt" / m.filename();
    fs::create_directories(txt);
    colmap.Run("model_converter",
               {"--input_path", m.string(), "--output_path", txt.string(), "--output_type", "TXT"});
    sfm::TextModel model = sfm::ReadTextModel(txt.string());
    if (model.images.size() > best.images.size() ||
        (model.images.size() == best.images.size() && model.points.size() > best.points.size()))
      best = std::move(model);
  }
  auto& m = score.metrics;
  m["registered_images"] = static_cast<double>(best.images.size());
  m["registered_fraction"] = static_cast<double>(best.images.size()) / score.num_images;
  m["num_models"] = score.num_models;
  if (best.images.size() < 2) {
    say("no model");
    return score;
  }
  score.has_model = true;
  std::vector<sfm::Camera> ref_cams, est_cams;
  for (const auto& [id, im] : best.images) {
    auto it = ref_camera.find(im.name);
    if (it == ref_camera.end())
      throw IoError("COLMAP registered an image not in the reference: '" + im.name + "'");
    ref_cams.push_back(it->second);
    est_cams.push_back({im.R(), im.Centre()});
  }
  double track_sum = 0, weighted_error = 0;
  std::vector<double> point_errors;
  for (const auto& p : best.points) {
    track_sum += p.track_length;
    weighted_error += p.error * p.track_length;
    point_errors.push_back(p.error);
  }
  m["points3d"] = static_cast<double>(best.points.size());
  m["mean_track_length"] = best.points.empty() ? 0 : track_sum / best.points.size();
  m["reprojection_error_mean"] = track_sum > 0 ? weighted_error / track_sum : std::nan("");
  m["reprojection_error_median"] = Median(point_errors);
  const sfm::Similarity sim = sfm::AlignCameras(ref_cams, est_cams);
  const sfm::CameraErrors err = sfm::AlignmentErrors(ref_cams, est_cams, sim);
  double diameter = 0;
  for (const auto& a : ref_camera)
    for (const auto& b : ref_camera)
      diameter = std::max(diameter, cv::norm(a.second.centre - b.second.centre));
  std::vector<double> rel;
  for (double c : err.centre) rel.push_back(diameter > 0 ? c / diameter : std::nan(""));
  m["rotation_error_median"] = Median(err.rotation_deg);
  m["rotation_error_max"] = Max(err.rotation_deg);
  m["centre_error_median"] = Median(err.centre);
  m["centre_error_max"] = Max(err.centre);
  m["centre_error_rel_median"] = Median(rel);
  m["centre_error_rel_max"] = Max(rel);
  say("registered " + std::to_string(best.images.size()) + "/" + std::to_string(score.num_images) +
      ", " + std::to_string(best.points.size()) + " points, median reprojection error " +
      std::to_string(m["reprojection_error_median"]) + " px");
  return score;
}

std::string ColmapVersion(const SfmEvalOptions& o, const std::string& log) {
  sfm::RunProcess({o.colmap, "help"}, log);
  std::ifstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("COLMAP", 0) == 0) return line;
  }
  return "unknown";
}

}  // namespace

bool SfmEvalOptions::Check(std::string* error) const {
  std::ostringstream msg;
  FeatureOptions f = features;
  if (f.detector == kColmapSift) f.detector = "sift";  // validated like any OpenCV detector
  std::string feature_error;
  if (!f.Check(&feature_error)) {
    msg << feature_error;
  } else if (features.descriptor != "sift" && features.descriptor != "rootsift") {
    msg << "Invalid SfmEvalOptions::features.descriptor = '" << features.descriptor
        << "'. Violated constraint: sift or rootsift (COLMAP imports 128-D descriptors)";
  } else if (colmap.empty()) {
    msg << "Invalid SfmEvalOptions::colmap = ''. Violated constraint: a program name or path";
  } else if (work_dir.empty()) {
    msg << "Invalid SfmEvalOptions::work_dir = ''. Violated constraint: a folder path";
  } else if (num_threads < 0) {
    msg << "Invalid SfmEvalOptions::num_threads = " << num_threads << ". Violated constraint: >= 0";
  } else if (!(max_ratio > 0 && max_ratio <= 1)) {
    msg << "Invalid SfmEvalOptions::max_ratio = " << max_ratio
        << ". Violated constraint: 0 < max_ratio <= 1";
  } else if (!(max_distance > 0 && max_distance <= 2)) {
    msg << "Invalid SfmEvalOptions::max_distance = " << max_distance
        << ". Violated constraint: 0 < max_distance <= 2";
  }
  if (msg.str().empty()) return true;
  if (error) *error = msg.str();
  return false;
}

std::vector<std::string> FindSfmScenes(const std::string& root) {
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw IoError(root + ": not a directory");
  if (IsScene(root)) return {root};
  std::vector<std::string> scenes;
  for (const auto& e : fs::directory_iterator(root)) {
    if (e.is_directory() && IsScene(e.path())) scenes.push_back(e.path().string());
  }
  std::sort(scenes.begin(), scenes.end());
  if (scenes.empty()) {
    throw IoError(root +
                  ": no scene found (a scene is a folder with images/ and a COLMAP text model "
                  "cameras.txt + images.txt in sparse/, sparse/0/, dslr_calibration_undistorted/ "
                  "or the folder itself; `ness make-benchmark sfm` writes such scenes)");
  }
  return scenes;
}

EvalResult EvaluateSfm(const std::string& root, const SfmEvalOptions& options) {
  util::ThrowIfInvalid(options);
  const std::vector<std::string> scenes = FindSfmScenes(root);
  const bool colmap_sift = options.features.detector == kColmapSift;
  std::unique_ptr<FeatureExtractor> extractor;
  if (!colmap_sift) extractor = FeatureExtractor::Create(options.features);
  EvalResult r;
  r.protocol = "sfm";
  r.method = colmap_sift ? std::string(kColmapSift)
                         : options.features.detector + "+" + options.features.descriptor;
  r.dataset = options.dataset.empty() ? fs::path(root).lexically_normal().filename().string()
                                      : options.dataset;
  if (r.dataset.empty()) r.dataset = "sfm";
  fs::create_directories(options.work_dir);
  r.versions["colmap"] =
      ColmapVersion(options, (fs::path(options.work_dir) / "colmap_version.log").string());
  r.text_parameters["detector"] = options.features.detector;
  r.text_parameters["descriptor"] = colmap_sift ? "colmap-sift" : options.features.descriptor;
  if (!options.features.model.empty()) r.text_parameters["model"] = options.features.model;
  r.numeric_parameters["num_keypoints"] = options.features.num_keypoints;
  r.numeric_parameters["patch_size"] = options.features.patch_size;
  r.numeric_parameters["max_ratio"] = options.max_ratio;
  r.numeric_parameters["max_distance"] = options.max_distance;
  r.numeric_parameters["cross_check"] = options.cross_check ? 1 : 0;
  r.numeric_parameters["num_threads"] = options.num_threads;
  r.numeric_parameters["random_seed"] = options.random_seed;
  if (!colmap_sift) {
    const DetectorSettings settings = options.features.EffectiveSettings();
    r.numeric_parameters.insert(settings.numeric.begin(), settings.numeric.end());
    r.text_parameters.insert(settings.text.begin(), settings.text.end());
  }
  std::string tag = r.method;
  std::replace(tag.begin(), tag.end(), '+', '_');
  std::map<std::string, std::vector<double>> pooled;  // metric -> per scene with a model
  double registered_sum = 0;
  for (const auto& scene : scenes) {
    const SceneScore s = EvaluateScene(scene, options, tag, extractor.get());
    ++r.num_pairs;
    if (!s.has_model) ++r.num_failures;
    for (const auto& [key, value] : s.metrics) {
      r.summaries[key][s.name] = value;
      if (s.has_model) pooled[key].push_back(value);
    }
    registered_sum += s.metrics.at("registered_fraction");
    r.summaries["num_images"][s.name] = s.num_images;
    r.timing["extract"] += s.extract_s;
    r.timing["match"] += s.match_s;
    r.timing["map"] += s.map_s;
  }
  for (const auto& [key, values] : pooled) {
    r.summaries[key]["all"] = std::accumulate(values.begin(), values.end(), 0.0) / values.size();
  }
  r.summaries["registered_fraction"]["all"] = registered_sum / scenes.size();
  r.timing["total_s"] = r.timing["extract"] + r.timing["match"] + r.timing["map"];
  return r;
}

}  // namespace ness
