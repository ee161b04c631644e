// SPDX-License-Identifier: MIT
// Internal pieces of the NeSS model shared with the NeSS-ST detector (libness only).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "ness/ness_model.hpp"

#include "host/nn/unet_arch.hpp"
#include "host/runtime.hpp"

namespace ness::internal {

// CV_32FC3 RGB in [0, 1] from a CV_8U / CV_16U / CV_32F image with 1 / 3 (BGR) / 4 (BGRA)
// channels; throws InvalidArgument otherwise.
cv::Mat ToRgbFloat(const cv::Mat& image);

// A model on an already opened runtime (the detector shares its device).
std::unique_ptr<NessModel> LoadNessModel(const std::string& path,
                                         std::shared_ptr<host::Runtime> runtime);

// Tiling of NessModel::ComputeMap (docs/reliability.md, section Memory of NeSS-ST): an image
// whose zero-padded size exceeds interior + 2 * halo on a side is computed in tiles of
// `interior` map pixels (a multiple of the size multiple), each with `halo` more pixels of image
// on every side that has them.
constexpr int kNessTileInterior = 1024;
// The halo: the receptive field's reach rounded up to the size multiple (128 for NeSS-ST).
int NessTileHalo(const host::nn::UNetArch& arch);
// Sets the interior of `model`'s tiles (tests force small tiles with it). Throws
// InvalidArgument unless it is a positive multiple of the size multiple.
void SetNessTileInterior(NessModel* model, int pixels);

}  // namespace ness::internal
