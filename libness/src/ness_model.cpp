// SPDX-License-Identifier: MIT
// NessModel: safetensors loading, image conversion (BGR -> RGB in [0, 1]), zero padding to a
// multiple of 16 and cropping back, on the U-Net engine.
#include "ness/ness_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iterator>
#include <opencv2/imgproc.hpp>
#include <string_view>
#include <vector>

#include "ness/error.hpp"

#include "host/nn/safetensors.hpp"
#include "host/nn/unet.hpp"
#include "host/runtime.hpp"
#include "host/util/sha256.hpp"
#include "libness/src/io/bounded_read.hpp"
#include "libness/src/ness_model_internal.hpp"

namespace ness {
namespace internal {

cv::Mat ToRgbFloat(const cv::Mat& image) {
  if (image.empty() || image.rows < 1 || image.cols < 1) throw InvalidArgument("NeSS: empty image");
  const int depth = image.depth(), ch = image.channels();
  if (depth != CV_8U && depth != CV_16U && depth != CV_32F)
    throw InvalidArgument("NeSS: image depth must be CV_8U, CV_16U or CV_32F");
  if (ch != 1 && ch != 3 && ch != 4)
    throw InvalidArgument("NeSS: image must have 1, 3 or 4 channels, has " + std::to_string(ch));
  cv::Mat f;
  const double scale = depth == CV_8U ? 1.0 / 255 : depth == CV_16U ? 1.0 / 65535 : 1.0;
  image.convertTo(f, CV_MAKETYPE(CV_32F, ch), scale);
  cv::Mat rgb;
  if (ch == 1)
    cv::cvtColor(f, rgb, cv::COLOR_GRAY2RGB);
  else if (ch == 3)
    cv::cvtColor(f, rgb, cv::COLOR_BGR2RGB);
  else
    cv::cvtColor(f, rgb, cv::COLOR_BGRA2RGB);
  return rgb;
}

// What the weights must satisfy beyond forming a U-Net: RGB in (3 input channels), one NeSS
// map out, and finite values (one NaN makes every map NaN). Throws IoError naming the tensor.
void CheckUsableForNess(const host::nn::UNetArch& arch,
                        const host::nn::TensorFile& file,
                        const std::string& path) {
  const std::string where = "U-Net weights '" + path + "': ";
  if (arch.in_channels != 3) {
    throw IoError(where + "tensor 'unet.down_layers.0.0.0.weight' takes " +
                  std::to_string(arch.in_channels) +
                  " input channels; NeSS-ST feeds RGB images, so it needs 3");
  }
  if (arch.out_channels() != 1) {
    throw IoError(where + "tensor 'unet.up_layers." + std::to_string(arch.levels() - 2) +
                  ".conv.1.0.weight' gives " + std::to_string(arch.out_channels()) +
                  " output channels; the NeSS map is one channel");
  }
  for (const auto& [name, tensor] : file.tensors) {
    const auto bad = std::find_if(
        tensor.f32.begin(), tensor.f32.end(), [](float v) { return !std::isfinite(v); });
    if (bad == tensor.f32.end()) continue;
    const auto count = std::count_if(
        tensor.f32.begin(), tensor.f32.end(), [](float v) { return !std::isfinite(v); });
    throw IoError(where + "tensor '" + name + "' holds " + (std::isnan(*bad) ? "NaN" : "inf") +
                  " (at index " + std::to_string(bad - tensor.f32.begin()) + "; " +
                  std::to_string(count) + " non-finite values in all)");
  }
}

class NessModelImpl : public NessModel {
 public:
  NessModelImpl(const std::string& path, std::shared_ptr<host::Runtime> rt)
      : path_(path), rt_(std::move(rt)) {
    host::nn::TensorFile file = host::nn::ReadSafetensors(path);
    // A `ness train` checkpoint also holds the optimiser and loop state under "train.": skip it,
    // so that a checkpoint serves as a model as it stands.
    for (auto it = file.tensors.begin(); it != file.tensors.end();)
      it = it->first.rfind("train.", 0) == 0 ? file.tensors.erase(it) : std::next(it);
    const host::nn::UNetArch arch = host::nn::InferArch(&file, path);
    CheckUsableForNess(arch, file, path);
    engine_ = std::make_unique<host::nn::UNetEngine<float>>(*rt_, arch);
    engine_->SetWeights(file, path);
  }

  cv::Mat ComputeMap(const cv::Mat& image) override {
    const cv::Mat rgb = ToRgbFloat(image);
    const int m = engine_->arch().size_multiple();
    const int h = (rgb.rows + m - 1) / m * m, w = (rgb.cols + m - 1) / m * m;
    std::vector<float> nchw(size_t(3) * h * w, 0.0f);  // zero padding right / bottom
    for (int y = 0; y < rgb.rows; ++y) {
      const float* row = rgb.ptr<float>(y);
      for (int x = 0; x < rgb.cols; ++x)
        for (int c = 0; c < 3; ++c) nchw[(size_t(c) * h + y) * w + x] = row[3 * x + c];
    }
    const std::vector<float> out = engine_->Run(nchw, 1, h, w, false);
    cv::Mat map(rgb.rows, rgb.cols, CV_32FC1);
    for (int y = 0; y < rgb.rows; ++y)
      std::copy(
          out.begin() + size_t(y) * w, out.begin() + size_t(y) * w + rgb.cols, map.ptr<float>(y));
    return map;
  }

  const std::string& path() const override { return path_; }
  std::string architecture() const override { return engine_->arch().ToString(); }
  long long parameter_count() const override {
    return host::nn::TrainableParameterCount(engine_->arch());
  }
  const DeviceInfo& device() const override { return rt_->info(); }
  size_t peak_device_bytes() const override { return engine_->memory().peak; }

 private:
  std::string path_;
  std::shared_ptr<host::Runtime> rt_;
  std::unique_ptr<host::nn::UNetEngine<float>> engine_;
};

std::unique_ptr<NessModel> LoadNessModel(const std::string& path,
                                         std::shared_ptr<host::Runtime> runtime) {
  return std::make_unique<NessModelImpl>(path, std::move(runtime));
}

}  // namespace internal

std::string DefaultModelPath() {
  if (const char* env = std::getenv("NESS_MODEL"); env != nullptr && *env != '\0') {
    if (!std::filesystem::exists(env))
      throw IoError(std::string("$NESS_MODEL '") + env + "': no such file");
    return env;
  }
  for (const char* path : {NESS_SOURCE_MODEL, NESS_INSTALLED_MODEL})
    if (std::filesystem::exists(path)) return path;
  throw IoError(
      std::string("no default NeSS-ST model: pass --model FILE or set $NESS_MODEL (tried ") +
      NESS_SOURCE_MODEL + " and " + NESS_INSTALLED_MODEL + ")");
}

std::string ModelFileSha256(const std::string& path) {
  const std::vector<uint8_t> bytes = io::ReadRegularFile(path, uint64_t(1) << 32, "");
  return host::Sha256Hex(
      std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

std::unique_ptr<NessModel> NessModel::Load(const std::string& path, const DeviceOptions& device) {
  std::string error;
  if (!device.Check(&error)) throw InvalidArgument(error);
  return internal::LoadNessModel(path, host::Runtime::Create(device));
}

}  // namespace ness
