// SPDX-License-Identifier: MIT
// `ness make-benchmark sfm` (ness/eval/sfm_benchmark.hpp): reads the photos, renders every scene
// and writes its images and ground-truth COLMAP text model, each file atomically.
#include "ness/eval/sfm_benchmark.hpp"

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "ness/error.hpp"
#include "ness/feature_io.hpp"

#include "base/io/atomic_file.hpp"
#include "base/util/check_options.hpp"
#include "libness/src/eval/sfm/colmap_text.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

bool IsPhoto(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), ::tolower);
  return e == ".jpg" || e == ".jpeg" || e == ".png" || e == ".ppm";
}

}  // namespace

std::vector<std::string> MakeSfmBenchmark(const std::string& photos_dir,
                                          const std::string& output_dir,
                                          const SfmBenchmarkOptions& options) {
  util::ThrowIfInvalid(options);
  std::error_code ec;
  if (!fs::is_directory(photos_dir, ec)) throw IoError(photos_dir + ": not a directory");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(photos_dir)) {
    if (e.is_regular_file() && IsPhoto(e.path())) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<cv::Mat> photos;
  nlohmann::json used = nlohmann::json::array();
  for (const auto& f : files) {
    cv::Mat img = cv::imread(f.string(), cv::IMREAD_COLOR);
    if (img.empty()) throw IoError(f.string() + ": cannot read photo");
    if (img.cols < 64 || img.rows < 64) continue;
    const double s = std::min(1.0, 2048.0 / std::max(img.cols, img.rows));
    if (s < 1) cv::resize(img, img, cv::Size(), s, s, cv::INTER_AREA);
    photos.push_back(img);
    used.push_back(f.filename().string());
  }
  if (photos.size() < 3) {
    throw InvalidArgument(photos_dir +
                          ": fewer than 3 photos of at least 64 x 64 (*.jpg, *.png, *.ppm; "
                          "scripts/fetch_photos.sh fills data/photos)");
  }
  std::vector<std::string> names;
  nlohmann::json scenes = nlohmann::json::array();
  for (int s = 0; s < options.num_scenes; ++s) {
    const SfmScene scene = RenderSfmScene(photos, options, s);
    const fs::path dir = fs::path(output_dir) / scene.name;
    fs::create_directories(dir / "images", ec);
    if (ec) throw IoError((dir / "images").string() + ": cannot create: " + ec.message());
    sfm::TextModel gt;
    gt.cameras[1] = {
        1, "PINHOLE", scene.width, scene.height, {scene.fx, scene.fy, scene.cx, scene.cy}};
    uint32_t id = 1;
    for (const auto& v : scene.views) {
      WritePng((dir / "images" / v.name).string(), v.image);
      sfm::TextImage im;
      im.id = id++;
      sfm::RotationToQuaternion(v.R, im.q);
      im.t = v.t;
      im.camera_id = 1;
      im.name = v.name;
      gt.images[im.id] = im;
    }
    sfm::WriteTextModel((dir / "sparse").string(), gt);
    names.push_back(scene.name);
    scenes.push_back({{"name", scene.name},
                      {"path", scene.path},
                      {"num_views", static_cast<int>(scene.views.size())}});
  }
  nlohmann::json meta = {{"generator", "ness make-benchmark sfm"},
                         {"seed", options.seed},
                         {"num_scenes", options.num_scenes},
                         {"num_views", options.num_views},
                         {"width", options.width},
                         {"height", options.height},
                         {"focal_px", options.focal_px},
                         {"noise_sigma", options.noise_sigma},
                         {"lighting", options.lighting},
                         {"photos", used},
                         {"scenes", scenes}};
  io::WriteFileAtomic((fs::path(output_dir) / "benchmark.json").string(), meta.dump(2) + "\n");
  return names;
}

}  // namespace ness
