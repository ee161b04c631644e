// SPDX-License-Identifier: MIT
// Fuzzes the .npy / .npz writer (libness/src/io/npy, npz) against the reader: arrays built from the
// input (names, shapes, float32 / float64 / int64 values) are encoded, read back and must come
// back equal.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "fuzz/fuzz_util.hpp"
#include "libness/src/io/npy.hpp"
#include "libness/src/io/npz.hpp"

namespace {

bool SameValue(double a, double b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ness::fuzz::InputReader in(data, size);
  std::vector<ness::io::NpyArray> arrays;
  std::vector<std::vector<double>> expected;
  const int count = static_cast<int>(in.Range(1, 4));
  for (int a = 0; a < count; ++a) {
    // The writer's names are the project's own ("keypoints", "scores"): letters, digits, '_'.
    std::string name = "a" + std::to_string(a);
    for (char c : in.Text(8)) {
      name += "abcdefghijklmnopqrstuvwxyz0123456789_"[static_cast<unsigned char>(c) % 37];
    }
    std::vector<uint64_t> shape;
    uint64_t elements = 1;
    const int rank = static_cast<int>(in.Range(0, 3));
    for (int d = 0; d < rank; ++d) {
      shape.push_back(static_cast<uint64_t>(in.Range(0, 6)));
      elements *= shape.back();
    }
    std::vector<double> values;
    for (uint64_t i = 0; i < elements; ++i) values.push_back(in.Double());
    const int kind = static_cast<int>(in.Range(0, 2));
    if (kind == 0) {
      std::vector<float> f(values.begin(), values.end());
      for (size_t i = 0; i < f.size(); ++i) values[i] = f[i];
      arrays.push_back(ness::io::MakeFloatArray(name, shape, f));
    } else if (kind == 1) {
      arrays.push_back(ness::io::MakeDoubleArray(name, shape, values));
    } else {
      std::vector<int64_t> v;
      for (auto& x : values) {
        v.push_back(in.Range(-1000000, 1000000));
        x = static_cast<double>(v.back());
      }
      arrays.push_back(ness::io::MakeInt64Array(name, shape, v));
    }
    expected.push_back(values);
  }
  // Names must differ (an archive holds one entry per name).
  for (size_t i = 0; i < arrays.size(); ++i) {
    for (size_t j = 0; j < i; ++j) {
      if (arrays[i].name == arrays[j].name) return 0;
    }
  }
  std::vector<uint8_t> bytes;
  if (!ness::fuzz::Parses([&] { bytes = ness::io::EncodeNpz(arrays); })) return 0;
  const std::string path = ness::fuzz::WriteScratch("roundtrip.npz", bytes.data(), bytes.size());
  const std::map<std::string, std::string> entries = ness::io::ReadNpzEntries(path);
  if (entries.size() != arrays.size()) std::abort();
  for (size_t i = 0; i < arrays.size(); ++i) {
    const auto it = entries.find(arrays[i].name);
    if (it == entries.end()) std::abort();
    const ness::io::NpyContent content = ness::io::ParseNpy(it->second, arrays[i].name);
    if (content.is_object || content.array.shape.size() != arrays[i].shape.size()) std::abort();
    for (size_t d = 0; d < arrays[i].shape.size(); ++d) {
      if (static_cast<uint64_t>(content.array.shape[d]) != arrays[i].shape[d]) std::abort();
    }
    if (content.array.data.size() != expected[i].size()) std::abort();
    for (size_t k = 0; k < expected[i].size(); ++k) {
      if (!SameValue(content.array.data[k], expected[i][k])) std::abort();
    }
  }
  return 0;
}
