// SPDX-License-Identifier: MIT
// TrainingOptions: validation, the effective border, and the trajectory config JSON.
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "ness/error.hpp"
#include "ness/ness_model.hpp"
#include "ness/training.hpp"

#include "base/util/enum_names.hpp"

namespace ness {

namespace {

constexpr util::EnumName<TrainingTarget> kTargetNames[] = {
    {TrainingTarget::kStability, "stability"},
    {TrainingTarget::kRepeatability, "repeatability"},
};

}  // namespace

std::string ToString(TrainingTarget target) {
  return util::NameOf(kTargetNames, target, "repeatability");
}

TrainingTarget ParseTrainingTarget(const std::string& name) {
  if (const auto target = util::ValueNamed(kTargetNames, name)) return *target;
  throw InvalidArgument("unknown training target '" + name +
                        "' (valid: " + util::NameList(kTargetNames) + ")");
}

int TrainingOptions::EffectiveBorder() const {
  if (border >= 0) return border;
  const int p = nms_size + 2 * stability_border;
  const int ps = static_cast<int>(std::floor(p * scale_factor)) / 2 * 2 + 1;
  return ps + static_cast<int>(std::floor(4 * scale_factor));
}

std::string TrainingOptions::TrajectoryConfig() const {
  nlohmann::json j = {{"crop_size", crop_size},
                      {"batch_size", batch_size},
                      {"learning_rate", learning_rate},
                      {"num_keypoints", num_keypoints},
                      {"num_homographies", num_homographies},
                      {"scale_factor", scale_factor},
                      {"nms_size", nms_size},
                      {"stability_border", stability_border},
                      {"shi_threshold", shi_threshold},
                      {"border", EffectiveBorder()},
                      {"min_ness", min_ness},
                      {"max_ness", max_ness},
                      {"base_detector", ToString(base_detector)},
                      {"target", ToString(target)},
                      {"network_width", network_width},
                      {"skip_bad_images", skip_bad_images}};
  // Options added later enter only when set, so that older checkpoints still resume.
  if (weak_weight != 0.0f) j["weak_weight"] = weak_weight;
  if (photometric != 0.0f) j["photometric"] = photometric;
  if (!init_model.empty()) j["init_model_sha256"] = ModelFileSha256(init_model);
  return j.dump();  // keys sorted: canonical
}

bool TrainingOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& field, const std::string& value, const std::string& rule) {
    if (error) {
      *error =
          "Invalid TrainingOptions::" + field + " = " + value + ". Violated constraint: " + rule;
    }
    return false;
  };
  auto s = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return std::string(buf);
  };
  if (train_list.empty()) return fail("train_list", "\"\"", "a list file or folder is given");
  if (output_dir.empty()) return fail("output_dir", "\"\"", "an output directory is given");
  if (crop_size < 16 || crop_size > 4096 || crop_size % 16 != 0) {
    return fail("crop_size", s(crop_size), "crop_size is a multiple of 16 in [16, 4096]");
  }
  if (batch_size < 1 || batch_size > 1024) {
    return fail("batch_size", s(batch_size), "batch_size in [1, 1024]");
  }
  if (static_cast<double>(crop_size) * crop_size * batch_size > kMaxTrainingBatchPixels) {
    return fail("batch_size",
                s(batch_size),
                "crop_size^2 x batch_size <= " +
                    std::to_string(static_cast<long long>(kMaxTrainingBatchPixels)) +
                    " pixels (the U-Net's activations need about 1 KB per pixel)");
  }
  if (iterations < 0) return fail("iterations", s(iterations), "iterations >= 0");
  if (!(learning_rate > 0)) return fail("learning_rate", s(learning_rate), "learning_rate > 0");
  if (num_keypoints < 1 || num_keypoints > 1000000) {
    return fail("num_keypoints", s(num_keypoints), "num_keypoints in [1, 1000000]");
  }
  if (num_homographies < 1 || num_homographies > 10000) {
    return fail("num_homographies", s(num_homographies), "num_homographies in [1, 10000]");
  }
  if (!(scale_factor > 1)) return fail("scale_factor", s(scale_factor), "scale_factor > 1");
  if (nms_size < 1 || nms_size % 2 == 0) {
    return fail("nms_size", s(nms_size), "nms_size is odd and >= 1");
  }
  if (stability_border < 1) {
    return fail("stability_border", s(stability_border), "stability_border >= 1");
  }
  if (!(shi_threshold >= 0)) return fail("shi_threshold", s(shi_threshold), "shi_threshold >= 0");
  if (border < -1) return fail("border", s(border), "border >= 0 (or -1 for ps + floor(4 d))");
  if (2 * EffectiveBorder() >= crop_size) {
    return fail("border", s(EffectiveBorder()), "2 * border < crop_size");
  }
  if (!(max_ness > min_ness)) return fail("max_ness", s(max_ness), "max_ness > min_ness");
  if (!(weak_weight >= 0 && weak_weight <= 1)) {
    return fail("weak_weight", s(weak_weight), "weak_weight in [0, 1]");
  }
  if (!(photometric >= 0 && photometric <= 1)) {
    return fail("photometric", s(photometric), "photometric in [0, 1]");
  }
  if (base_detector != DetectorKind::kShiTomasi && base_detector != DetectorKind::kHarris &&
      base_detector != DetectorKind::kDoH && base_detector != DetectorKind::kLoG) {
    return fail("base_detector", ToString(base_detector), "one of shi-tomasi, harris, doh, log");
  }
  if (network_width < 4 || network_width > 256 || network_width % 4 != 0) {
    return fail("network_width",
                s(network_width),
                "network_width is a multiple of 4 in [4, 256] (4 w channels must fill "
                "16-channel blocks)");
  }
  if (checkpoint_every < 1) {
    return fail("checkpoint_every", s(checkpoint_every), "checkpoint_every >= 1");
  }
  if (validate_every < 0) return fail("validate_every", s(validate_every), "validate_every >= 0");
  if (log_every < 1) return fail("log_every", s(log_every), "log_every >= 1");
  if (workers < 1 || workers > 256) return fail("workers", s(workers), "workers in [1, 256]");
  if (queue_capacity < 1 || queue_capacity > 64) {
    return fail("queue_capacity", s(queue_capacity), "queue_capacity in [1, 64]");
  }
  if (val_image_width < 32 || val_image_height < 32 || val_image_width > 8192 ||
      val_image_height > 8192) {
    return fail(
        "val_image_width", s(val_image_width), "val_image_width, val_image_height in [32, 8192]");
  }
  if (val_num_keypoints < 1 || val_num_keypoints > 1000000) {
    return fail("val_num_keypoints", s(val_num_keypoints), "val_num_keypoints in [1, 1000000]");
  }
  if (val_crops_per_image < 1 || val_crops_per_image > 1000) {
    return fail("val_crops_per_image", s(val_crops_per_image), "val_crops_per_image in [1, 1000]");
  }
  return device.Check(error);
}

std::string TrainingSummary::Summary() const {
  char buf[512];
  std::snprintf(buf,
                sizeof buf,
                "iterations %lld -> %lld%s, final loss %.6g, %.1f s, %.3f it/s, data wait %.2f s, "
                "best validation %.6g at %lld, checkpoint %s\n",
                first_iteration,
                iteration,
                interrupted ? " (interrupted)" : "",
                final_loss,
                seconds,
                iterations_per_second,
                data_wait_seconds,
                best_metric,
                best_iteration,
                checkpoint.c_str());
  std::string out = buf;
  if (ranks > 1) {
    std::snprintf(buf,
                  sizeof buf,
                  "data-parallel over %d ranks, %.0f bytes sent per iteration by each rank\n",
                  ranks,
                  bytes_sent_per_step);
    out += buf;
  }
  return out;
}

}  // namespace ness
