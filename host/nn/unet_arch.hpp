// SPDX-License-Identifier: MIT
// The NeSS U-Net architecture (docs/algorithm.md section 6) as data: channel widths per level, the
// parameter list with the authors' PyTorch tensor names, shapes and fan-ins, PyTorch-default
// initialisation, and validation of a loaded weight file (names, shapes, dtypes) with clear errors.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "host/nn/safetensors.hpp"

namespace ness::host::nn {

// Levels l = 0..L-1 run at resolution 1/2^l. Down block 0 is conv(in->d0), conv(d0->d0); down
// block l >= 1 is BN(d[l-1]), ReLU, MaxPool 2x2, conv(d[l-1]->d[l]), conv(d[l]->d[l]). Up block
// i = 0..L-2 is BN(in), ReLU, ConvTranspose 2x2/2 (in->in), concat [up, skip], conv(in+skip ->
// in+skip), conv(in+skip -> up[i]), with in = d[L-1] for i = 0 else up[i-1], skip = d[L-2-i].
// The output (up.back() channels) is clamped to [min_output, max_output].
struct UNetArch {
  int in_channels = 3;
  std::vector<int> down_channels = {16, 32, 64, 64, 64};
  std::vector<int> up_channels = {64, 64, 64, 1};
  float min_output = 0.0f;   // the authors' min_ness 0
  float max_output = 32.0f;  // the authors' max_ness 32

  // The paper's network (the defaults above).
  static UNetArch Paper();
  // The paper's shape with base width w instead of 16: down {w, 2w, 4w, 4w, 4w}, up {4w, 4w, 4w,
  // 1}.
  static UNetArch Scaled(int width);

  int levels() const { return static_cast<int>(down_channels.size()); }
  // H and W of the input must be multiples of this (2^(levels - 1); 16 for the paper).
  int size_multiple() const { return 1 << (levels() - 1); }
  int out_channels() const { return up_channels.back(); }
  int UpIn(int i) const { return i == 0 ? down_channels.back() : up_channels[i - 1]; }
  int UpSkip(int i) const { return down_channels[levels() - 2 - i]; }
  int UpOut(int i) const { return up_channels[i]; }

  // "down 16,32,64,64,64 up 64,64,64,1 in 3".
  std::string ToString() const;
  // Returns false and fills *error when the description is inconsistent.
  bool Check(std::string* error) const;
};

enum class ParamKind {
  kConvWeight,   // [out, in, 3, 3]
  kConvBias,     // [out]
  kConvTWeight,  // [in, out, 2, 2] (PyTorch ConvTranspose2d layout)
  kConvTBias,    // [out]
  kBnWeight,     // gamma [C]
  kBnBias,       // beta [C]
  kBnMean,       // running_mean [C]
  kBnVar,        // running_var [C]
  kBnCount,      // num_batches_tracked, int64 scalar
};

struct ParamSpec {
  std::string name;  // e.g. "unet.down_layers.1.3.0.weight"
  ParamKind kind;
  std::vector<int64_t> shape;
  int fan_in = 0;  // as torch.nn.init computes it from the layer's weight (conv / convT only)
  bool trainable() const;  // weights, biases, gamma, beta (not the running statistics)
  bool is_float() const { return kind != ParamKind::kBnCount; }
};

// Every tensor of the network in a fixed canonical order (84 for the paper's network).
std::vector<ParamSpec> ParamSpecs(const UNetArch& arch);
// Number of float values over the trainable tensors.
int64_t TrainableParameterCount(const UNetArch& arch);

// PyTorch's default initialisation: conv and transposed-conv weights Kaiming-uniform with
// a = sqrt(5) (bound 1/sqrt(fan_in)), biases U(-1/sqrt(fan_in), 1/sqrt(fan_in)), BatchNorm gamma 1,
// beta 0, running mean 0, running var 1, num_batches_tracked 0. Deterministic for a seed (own
// generator: the values differ from torch's RNG, the distributions are the same).
TensorFile InitialWeights(const UNetArch& arch, uint64_t seed);

// Checks that `file` holds exactly the tensors of `arch` with the right shapes and dtypes. Throws
// IoError naming `source` and listing the problems (missing, unexpected, wrong shape / dtype).
void ValidateWeights(const UNetArch& arch, const TensorFile& file, const std::string& source);

// Reads the architecture from the weight shapes (down/up channel counts, number of levels), then
// validates. Names may carry a common two-character prefix before "unet." (the authors' release
// format), which is stripped in place. Throws IoError naming `source`.
UNetArch InferArch(TensorFile* file, const std::string& source);

}  // namespace ness::host::nn
