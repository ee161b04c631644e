// SPDX-License-Identifier: MIT
// TrainingValidator: the held-out homography benchmark and the fixed validation crops of
// `ness train` (see training_validation.hpp).
#include "libness/src/training/training_validation.hpp"

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <utility>

#include "ness/error.hpp"

#include "host/nn/safetensors.hpp"
#include "libness/src/training/counter_rng.hpp"

namespace ness::internal {
namespace fs = std::filesystem;
using training::DeriveSeed;
using training::RngStream;

namespace {

// Validation homographies and crops never share a stream with training: a different seed.
uint64_t ValidationSeed(uint64_t seed) { return seed ^ 0x76616c6964617465ull; }  // "validate"

std::string ReadText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

double Split(const std::map<std::string, double>& maa, const std::string& split) {
  auto it = maa.find(split);
  return it == maa.end() ? 0 : it->second;
}

}  // namespace

TrainingValidator::TrainingValidator(const TrainingOptions& options,
                                     const std::vector<std::string>& val_images,
                                     HomographyValidation validation)
    : options_(options),
      validation_(std::move(validation)),
      dir_((fs::path(options.output_dir) / "validation").string()) {
  if (val_images.empty()) throw InvalidArgument("TrainingValidator: no validation photos");
  const fs::path dir(dir_), photos = dir / "photos", bench = dir / "hpatches";
  nlohmann::json settings = {{"width", options.val_image_width},
                             {"height", options.val_image_height},
                             {"seed", static_cast<uint32_t>(options.seed)},
                             {"photos", val_images}};
  const fs::path stamp = dir / "settings.json";
  if (!(fs::exists(stamp) && ReadText(stamp) == settings.dump() && fs::exists(bench))) {
    std::error_code ec;
    fs::remove_all(dir, ec);
    fs::create_directories(photos);
    // The benchmark maker reads a folder: link the listed photos in, numbered (names may repeat
    // across folders), keeping their extension.
    for (size_t i = 0; i < val_images.size(); ++i) {
      const fs::path src = fs::absolute(val_images[i]);
      char prefix[32];
      std::snprintf(prefix, sizeof prefix, "%03zu_", i);
      const fs::path dst = photos / (prefix + src.filename().string());
      fs::create_symlink(src, dst, ec);
      if (ec) fs::copy_file(src, dst);
    }
    validation_.make_benchmark(photos.string(), bench.string());
    std::ofstream out(stamp);
    out << settings.dump();
    if (!out) throw IoError("cannot write '" + stamp.string() + "'");
  }
  bench_ = bench.string();

  // Fixed loss crops: every photo val_crops_per_image times (one pass per "epoch" of the
  // scheduler's permutation), the same crops at every validation.
  training::BatchSchedulerOptions so;
  so.crop_size = options.crop_size;
  so.batch_size = options.batch_size;
  so.num_workers = 1;
  so.seed = ValidationSeed(options.seed);
  const long long samples = static_cast<long long>(val_images.size()) * options.val_crops_per_image;
  so.end_iteration = (samples + so.batch_size - 1) / so.batch_size;
  training::BatchScheduler scheduler(val_images, so);
  for (long long i = 0; i < so.end_iteration; ++i) loss_batches_.push_back(scheduler.Next());
}

training::ValidationResult TrainingValidator::Run(training::UNetTrainer<float>& trainer) {
  training::ValidationResult r;
  r.metric = "h_maa";
  r.higher_is_better = true;
  double loss = 0;
  long long counted = 0;
  for (size_t b = 0; b < loss_batches_.size(); ++b) {
    const training::StepStats s = trainer.EvaluateLoss(
        loss_batches_[b], DeriveSeed(ValidationSeed(options_.seed), RngStream::kHomography, b));
    loss += s.loss * s.images_counted;
    counted += s.images_counted;
  }
  r.extra["mean_loss"] = counted > 0 ? loss / counted : 0.0;

  const std::string model = (fs::path(dir_) / "model.safetensors").string();
  host::nn::WriteSafetensors(model, trainer.engine().GetWeights());
  const std::map<std::string, double> maa = validation_.score(bench_, "ness-st", model);
  r.value = Split(maa, "all");
  r.extra["h_maa_illumination"] = Split(maa, "illumination");
  r.extra["h_maa_viewpoint"] = Split(maa, "viewpoint");
  if (shi_tomasi_maa_ < 0)
    shi_tomasi_maa_ = Split(validation_.score(bench_, "shi-tomasi", ""), "all");
  r.extra["shi_tomasi_h_maa"] = shi_tomasi_maa_;
  return r;
}

}  // namespace ness::internal
