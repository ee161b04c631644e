// SPDX-License-Identifier: MIT
// U-Net parameter naming (the authors' PyTorch module paths), initialisation and validation.
#include "host/nn/unet_arch.hpp"

#include <cmath>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "ness/error.hpp"

namespace ness::host::nn {
namespace {

std::string Join(const std::vector<int>& v) {
  std::ostringstream out;
  for (size_t i = 0; i < v.size(); ++i) out << (i ? "," : "") << v[i];
  return out.str();
}

void AddConv(std::vector<ParamSpec>* specs, const std::string& prefix, int in, int out) {
  specs->push_back({prefix + ".weight", ParamKind::kConvWeight, {out, in, 3, 3}, in * 9});
  specs->push_back({prefix + ".bias", ParamKind::kConvBias, {out}, in * 9});
}

void AddBn(std::vector<ParamSpec>* specs, const std::string& prefix, int c) {
  specs->push_back({prefix + ".weight", ParamKind::kBnWeight, {c}, 0});
  specs->push_back({prefix + ".bias", ParamKind::kBnBias, {c}, 0});
  specs->push_back({prefix + ".running_mean", ParamKind::kBnMean, {c}, 0});
  specs->push_back({prefix + ".running_var", ParamKind::kBnVar, {c}, 0});
  specs->push_back({prefix + ".num_batches_tracked", ParamKind::kBnCount, {}, 0});
}

// torch.nn.init._calculate_fan_in_and_fan_out uses weight.size(1) * kernel area as fan_in; for
// ConvTranspose2d (weight [in, out, k, k]) that is out * k * k.
void AddConvT(std::vector<ParamSpec>* specs, const std::string& prefix, int in, int out) {
  specs->push_back({prefix + ".weight", ParamKind::kConvTWeight, {in, out, 2, 2}, out * 4});
  specs->push_back({prefix + ".bias", ParamKind::kConvTBias, {out}, out * 4});
}

// Uniform in [-bound, bound) from 53 random bits: identical on every platform for a seed.
float Uniform(std::mt19937_64& rng, double bound) {
  const double u = static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
  return static_cast<float>((2.0 * u - 1.0) * bound);
}

}  // namespace

UNetArch UNetArch::Paper() { return UNetArch{}; }

UNetArch UNetArch::Scaled(int width) {
  UNetArch a;
  a.down_channels = {width, 2 * width, 4 * width, 4 * width, 4 * width};
  a.up_channels = {4 * width, 4 * width, 4 * width, 1};
  return a;
}

std::string UNetArch::ToString() const {
  return "down " + Join(down_channels) + " up " + Join(up_channels) + " in " +
         std::to_string(in_channels);
}

bool UNetArch::Check(std::string* error) const {
  auto fail = [&](const std::string& what) {
    if (error) *error = "Invalid UNetArch (" + ToString() + "): " + what;
    return false;
  };
  if (in_channels < 1) return fail("in_channels >= 1 violated");
  if (down_channels.size() < 2 || down_channels.size() > 8)
    return fail("2 to 8 down levels required");
  if (up_channels.size() + 1 != down_channels.size())
    return fail("one up block fewer than down blocks required");
  for (int c : down_channels)
    if (c < 1 || c > 4096) return fail("down channels in [1, 4096] required");
  for (int c : up_channels)
    if (c < 1 || c > 4096) return fail("up channels in [1, 4096] required");
  if (!(min_output <= max_output)) return fail("min_output <= max_output required");
  return true;
}

bool ParamSpec::trainable() const {
  return kind != ParamKind::kBnMean && kind != ParamKind::kBnVar && kind != ParamKind::kBnCount;
}

std::vector<ParamSpec> ParamSpecs(const UNetArch& arch) {
  std::string error;
  if (!arch.Check(&error)) throw InvalidArgument(error);
  std::vector<ParamSpec> specs;
  const auto& d = arch.down_channels;
  AddConv(&specs, "unet.down_layers.0.0.0", arch.in_channels, d[0]);
  AddConv(&specs, "unet.down_layers.0.1.0", d[0], d[0]);
  for (int l = 1; l < arch.levels(); ++l) {
    const std::string p = "unet.down_layers." + std::to_string(l);
    AddBn(&specs, p + ".0", d[l - 1]);
    AddConv(&specs, p + ".3.0", d[l - 1], d[l]);
    AddConv(&specs, p + ".4.0", d[l], d[l]);
  }
  for (int i = 0; i + 1 < arch.levels(); ++i) {
    const std::string p = "unet.up_layers." + std::to_string(i);
    const int in = arch.UpIn(i), cat = in + arch.UpSkip(i);
    AddBn(&specs, p + ".up_conv.0", in);
    AddConvT(&specs, p + ".up_conv.2", in, in);
    AddConv(&specs, p + ".conv.0.0", cat, cat);
    AddConv(&specs, p + ".conv.1.0", cat, arch.UpOut(i));
  }
  return specs;
}

int64_t TrainableParameterCount(const UNetArch& arch) {
  int64_t n = 0;
  for (const auto& s : ParamSpecs(arch)) {
    if (!s.trainable()) continue;
    int64_t c = 1;
    for (int64_t x : s.shape) c *= x;
    n += c;
  }
  return n;
}

TensorFile InitialWeights(const UNetArch& arch, uint64_t seed) {
  std::mt19937_64 rng(seed);
  TensorFile file;
  for (const auto& s : ParamSpecs(arch)) {
    HostTensor t = s.is_float() ? HostTensor::F32(s.shape) : HostTensor::I64(s.shape);
    switch (s.kind) {
      case ParamKind::kConvWeight:
      case ParamKind::kConvTWeight:
      case ParamKind::kConvBias:
      case ParamKind::kConvTBias: {
        const double bound = 1.0 / std::sqrt(static_cast<double>(s.fan_in));
        for (float& v : t.f32) v = Uniform(rng, bound);
        break;
      }
      case ParamKind::kBnWeight:
      case ParamKind::kBnVar:
        for (float& v : t.f32) v = 1.0f;
        break;
      case ParamKind::kBnBias:
      case ParamKind::kBnMean:
      case ParamKind::kBnCount:
        break;
    }
    file.tensors.emplace(s.name, std::move(t));
  }
  file.metadata["ness.arch"] = arch.ToString();
  return file;
}

void ValidateWeights(const UNetArch& arch, const TensorFile& file, const std::string& source) {
  std::vector<std::string> problems;
  std::set<std::string> expected;
  for (const auto& s : ParamSpecs(arch)) {
    expected.insert(s.name);
    auto it = file.tensors.find(s.name);
    if (it == file.tensors.end()) {
      problems.push_back("missing tensor '" + s.name + "'");
      continue;
    }
    const HostTensor& t = it->second;
    const DType want = s.is_float() ? DType::kF32 : DType::kI64;
    if (t.dtype != want)
      problems.push_back("tensor '" + s.name + "' has dtype " + DTypeName(t.dtype) + ", expected " +
                         DTypeName(want));
    if (t.shape != s.shape) {
      HostTensor w;
      w.shape = s.shape;
      problems.push_back("tensor '" + s.name + "' has shape " + t.ShapeString() + ", expected " +
                         w.ShapeString());
    }
  }
  for (const auto& [name, t] : file.tensors) {
    (void)t;
    if (!expected.count(name)) problems.push_back("unexpected tensor '" + name + "'");
  }
  if (problems.empty()) return;
  std::string message =
      "U-Net weights '" + source + "' do not match the architecture (" + arch.ToString() + "): ";
  const size_t shown = std::min<size_t>(problems.size(), 8);
  for (size_t i = 0; i < shown; ++i) message += (i ? "; " : "") + problems[i];
  if (problems.size() > shown)
    message += "; and " + std::to_string(problems.size() - shown) + " more";
  throw IoError(message);
}

UNetArch InferArch(TensorFile* file, const std::string& source) {
  // Strip a common two-character prefix ("m.unet...." style) if every name has it.
  bool all_prefixed = !file->tensors.empty();
  std::string prefix;
  for (const auto& [name, t] : file->tensors) {
    (void)t;
    if (name.rfind("unet.", 0) == 0) {
      all_prefixed = false;
      break;
    }
    const std::string p = name.substr(0, 2);
    if (name.size() < 7 || name.compare(2, 5, "unet.") != 0 || (!prefix.empty() && p != prefix)) {
      all_prefixed = false;
      break;
    }
    prefix = p;
  }
  if (all_prefixed) {
    std::map<std::string, HostTensor> renamed;
    for (auto& [name, t] : file->tensors) renamed.emplace(name.substr(2), std::move(t));
    file->tensors = std::move(renamed);
  }
  auto shape_of = [&](const std::string& name) -> const std::vector<int64_t>* {
    auto it = file->tensors.find(name);
    if (it == file->tensors.end() || it->second.shape.size() != 4) return nullptr;
    return &it->second.shape;
  };
  const auto* first = shape_of("unet.down_layers.0.0.0.weight");
  if (!first)
    throw IoError("U-Net weights '" + source +
                  "': no 4-D tensor 'unet.down_layers.0.0.0.weight' (not a NeSS U-Net file?)");
  UNetArch arch;
  arch.in_channels = static_cast<int>((*first)[1]);
  arch.down_channels = {static_cast<int>((*first)[0])};
  for (int l = 1; l < 9; ++l) {
    const auto* s = shape_of("unet.down_layers." + std::to_string(l) + ".3.0.weight");
    if (!s) break;
    arch.down_channels.push_back(static_cast<int>((*s)[0]));
  }
  arch.up_channels.clear();
  for (int i = 0; i < 8; ++i) {
    const auto* s = shape_of("unet.up_layers." + std::to_string(i) + ".conv.1.0.weight");
    if (!s) break;
    arch.up_channels.push_back(static_cast<int>((*s)[0]));
  }
  std::string error;
  if (!arch.Check(&error))
    throw IoError("U-Net weights '" + source + "': inferred architecture is invalid: " + error);
  ValidateWeights(arch, *file, source);
  return arch;
}

}  // namespace ness::host::nn
