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

#include "base/util/check_options.hpp"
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

  // The map in one piece when the padded image fits one tile, else in overlapping tiles
  // (docs/reliability.md, section Memory of NeSS-ST): tile origins and sizes are multiples of
  // the size multiple, so every pooling window of a tile is one of the whole image, and each
  // tile reaches NessTileHalo() pixels beyond the part of the map it gives, which covers the
  // network's receptive field: that part is the untiled map (the zero padding of a cut edge only
  // reaches into the halo). Device memory then follows the tile, not the image.
  cv::Mat ComputeMap(const cv::Mat& image) override {
    const cv::Mat rgb = ToRgbFloat(image);
    const int m = engine_->arch().size_multiple();
    const int h = (rgb.rows + m - 1) / m * m, w = (rgb.cols + m - 1) / m * m;
    const int halo = NessTileHalo(engine_->arch());
    const int span = tile_interior_ + 2 * halo;  // the largest tile
    cv::Mat map(rgb.rows, rgb.cols, CV_32FC1);
    if (h <= span && w <= span) {
      Tile(rgb, 0, 0, h, w, 0, 0, rgb.rows, rgb.cols, &map);
      return map;
    }
    // Per axis: uncut when it fits one tile, else the fewest interiors of at most tile_interior_
    // pixels, of equal size on the m grid (a 1920 x 1088 image: two tiles of 1088 x 1088 side
    // by side, not four with two thin ones below). Fewer pixels are computed twice, the largest
    // tile is unchanged, and tiles of one shape reuse the tensor pool's buffers as they are.
    auto step = [&](int extent) {
      if (extent <= span) return extent;
      const int n = (extent + tile_interior_ - 1) / tile_interior_;
      return ((extent + n - 1) / n + m - 1) / m * m;
    };
    const int step_y = step(h);
    const int step_x = step(w);
    for (int ty = 0; ty < h; ty += step_y) {
      for (int tx = 0; tx < w; tx += step_x) {
        const int y0 = std::max(0, ty - halo), y1 = std::min(h, ty + step_y + halo);
        const int x0 = std::max(0, tx - halo), x1 = std::min(w, tx + step_x + halo);
        Tile(rgb,
             y0,
             x0,
             y1 - y0,
             x1 - x0,
             ty,
             tx,
             std::min(rgb.rows, ty + step_y),
             std::min(rgb.cols, tx + step_x),
             &map);
      }
    }
    return map;
  }

  void set_tile_interior(int pixels) {
    const int m = engine_->arch().size_multiple();
    if (pixels < m || pixels % m != 0) {
      throw InvalidArgument("NeSS tile interior " + std::to_string(pixels) +
                            " must be a positive multiple of " + std::to_string(m));
    }
    tile_interior_ = pixels;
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
  int tile_interior_ = kNessTileInterior;

  // Runs the network on rows [y0, y0 + th) x columns [x0, x0 + tw) of the zero-padded image and
  // copies its map rows [my0, my1) x columns [mx0, mx1) (image coordinates) into *map.
  void Tile(const cv::Mat& rgb,
            int y0,
            int x0,
            int th,
            int tw,
            int my0,
            int mx0,
            int my1,
            int mx1,
            cv::Mat* map) {
    std::vector<float> nchw(size_t(3) * th * tw, 0.0f);  // zero padding right / bottom
    const int rows = std::min(th, rgb.rows - y0), cols = std::min(tw, rgb.cols - x0);
    for (int y = 0; y < rows; ++y) {
      const float* row = rgb.ptr<float>(y0 + y) + 3 * size_t(x0);
      for (int x = 0; x < cols; ++x)
        for (int c = 0; c < 3; ++c) nchw[(size_t(c) * th + y) * tw + x] = row[3 * x + c];
    }
    const std::vector<float> out = engine_->Run(nchw, 1, th, tw, false);
    for (int y = my0; y < my1; ++y) {
      const auto from = out.begin() + size_t(y - y0) * tw + (mx0 - x0);
      std::copy(from, from + (mx1 - mx0), map->ptr<float>(y) + mx0);
    }
  }
};

int NessTileHalo(const host::nn::UNetArch& arch) {
  // The receptive field's reach from an output pixel, in image pixels: per level l (scale 2^l)
  // two 3x3 convolutions on the way down (2 * 2^l), the 2x2 max pooling below it (2^l), and
  // on the way up the 2x2 transposed convolution into it (2^l) and two 3x3 convolutions
  // (2 * 2^l). 122 for the 5 levels of NeSS-ST; rounded up to the size multiple (128).
  int reach = 0;
  for (int l = 0; l < arch.levels(); ++l) {
    reach += 2 << l;
    if (l + 1 < arch.levels()) reach += (1 << l) + (1 << l) + (2 << l);
  }
  const int m = arch.size_multiple();
  return (reach + m - 1) / m * m;
}

void SetNessTileInterior(NessModel* model, int pixels) {
  auto* impl = dynamic_cast<NessModelImpl*>(model);
  if (impl == nullptr) throw InvalidArgument("SetNessTileInterior: not a NeSS model of libness");
  impl->set_tile_interior(pixels);
}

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
  util::ThrowIfInvalid(device);
  return internal::LoadNessModel(path, host::Runtime::Create(device));
}

}  // namespace ness
