// SPDX-License-Identifier: MIT
// The NeSS regressor (docs/algorithm.md section 6) for inference: load a U-Net from a safetensors
// file (tensor names of the authors' PyTorch modules, architecture read from the shapes) and
// compute the NeSS map of an image of any size on the device. Not thread-safe; reuse one model for
// many images (device buffers are kept while the image size stays the same). A `ness train`
// checkpoint loads too: its training state (tensors named "train.*") is ignored.
//
// Any size: the network needs H and W divisible by 16 (2^(levels-1)). The image is ZERO-PADDED
// on the right and bottom to the next multiple (black pixels, RGB 0: what the first conv's own
// zero padding sees beyond the image) and the map is cropped back to H x W, so map pixel (i, j)
// belongs to image pixel (i, j): coordinates never shift and no border is lost. Images whose
// sides are already multiples are not padded at all.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "ness/device.hpp"

namespace ness {

// The model `ness-st` uses when no model file is given: $NESS_MODEL when set, else the shipped
// models/ness-st.safetensors of the source tree this library was built from, else the installed
// copy (<prefix>/share/ness/ness-st.safetensors); the first that exists. Throws IoError naming
// the places tried when none does (and when $NESS_MODEL names a missing file).
std::string DefaultModelPath();

// The SHA-256 (lowercase hex) of a model file, recorded by `ness extract` so that --resume
// refuses another model. Throws IoError naming the file when it cannot be read.
std::string ModelFileSha256(const std::string& path);

class NessModel {
 public:
  // Throws IoError (file missing or malformed, tensors that do not form a NeSS U-Net: the
  // message names the file and the tensors), DeviceError / BuildError on device trouble.
  static std::unique_ptr<NessModel> Load(const std::string& path, const DeviceOptions& device = {});
  virtual ~NessModel() = default;

  // The NeSS map: CV_32FC1, image.rows x image.cols, values in [0, 32] (smaller = more stable).
  // image: CV_8U, CV_16U (full range) or CV_32F (in [0, 1]) with 1 (grey, replicated to RGB),
  // 3 (BGR, as cv::imread returns; converted to RGB) or 4 (BGRA, alpha ignored) channels,
  // >= 1 x 1. Throws InvalidArgument otherwise. Inference mode (running statistics).
  virtual cv::Mat ComputeMap(const cv::Mat& image) = 0;

  virtual const std::string& path() const = 0;
  // "down 16,32,64,64,64 up 64,64,64,1 in 3".
  virtual std::string architecture() const = 0;
  virtual long long parameter_count() const = 0;  // trainable values
  virtual const DeviceInfo& device() const = 0;
  // Peak device memory of the model so far, bytes.
  virtual size_t peak_device_bytes() const = 0;
};

}  // namespace ness
