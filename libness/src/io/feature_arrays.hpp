// SPDX-License-Identifier: MIT
// The arrays every feature format stores for one image (shared by the hdf5 and npz writers),
// and the validation of image names used as hdf5 group and file names. Internal to libness.
#pragma once

#include <string>
#include <vector>

#include "ness/feature_io.hpp"

#include "libness/src/io/npy.hpp"

namespace ness::io {

// keypoints (N, 2) <f4 in hloc's convention (ness coordinate - 0.5) with the hdf5 attribute
// uncertainty (hloc's: the detection noise in pixels, 1 at full resolution), scores (N) <f4,
// base_scores (N) <f4, descriptors (D, N) <f4 when present, stability (N) <f4 when
// has_stability, image_size (2) <i8 = (width, height). as_half: scores, base_scores,
// descriptors and stability as <f2 (hloc's --as_half; the keypoints stay <f4, whose sub-pixel
// positions float16 would round to 0.5 px past 512 and 1 px past 1024). Throws
// InvalidArgument when the descriptor rows do not match the keypoints.
std::vector<NpyArray> FeatureArrays(const ImageFeatures& features, bool as_half = false);

// Throws InvalidArgument unless `name` is a usable relative name: non-empty, '/'-separated,
// no empty, "." or ".." component, no leading '/', no backslash or control character.
void CheckImageName(const std::string& name);

}  // namespace ness::io
