// SPDX-License-Identifier: MIT
// Reading and writing safetensors files (https://github.com/huggingface/safetensors format:
// 8-byte little-endian header length N, N bytes of UTF-8 JSON, then the raw tensor bytes).
// Only F32 and I64 tensors are supported (what the NeSS U-Net stores). The reader validates the
// whole header before touching data and throws ness::IoError naming the file and the problem;
// the writer goes through a temporary file renamed into place.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace ness::host::nn {

enum class DType { kF32, kI64 };

// "F32" / "I64" (the safetensors spellings).
const char* DTypeName(DType dtype);

// A tensor held on the host, row-major. Exactly one of f32 / i64 is used, per dtype.
struct HostTensor {
  DType dtype = DType::kF32;
  std::vector<int64_t> shape;  // empty = scalar (one element)
  std::vector<float> f32;
  std::vector<int64_t> i64;

  static HostTensor F32(std::vector<int64_t> shape, std::vector<float> values = {});
  static HostTensor I64(std::vector<int64_t> shape, std::vector<int64_t> values = {});
  // Product of the shape (1 for a scalar).
  int64_t NumElements() const;
  std::string ShapeString() const;  // "[64, 32, 3, 3]"
};

struct TensorFile {
  std::map<std::string, HostTensor> tensors;
  std::map<std::string, std::string> metadata;  // the optional "__metadata__" object
};

// Largest header accepted (bytes); the reference implementation uses the same bound.
constexpr uint64_t kMaxSafetensorsHeaderBytes = 100u * 1000u * 1000u;

// Parses a whole file held in memory. `name` is used in error messages. Throws IoError.
TensorFile ParseSafetensors(const std::vector<uint8_t>& bytes, const std::string& name);
// Reads and parses `path`. Throws IoError when it cannot be read or is malformed.
TensorFile ReadSafetensors(const std::string& path);

// The exact bytes WriteSafetensors stores: tensors in name order, contiguous, header padded with
// spaces to a multiple of 8. Throws InvalidArgument when a tensor's values do not match its shape.
std::vector<uint8_t> SerializeSafetensors(const TensorFile& file);
// Writes to `path` + a temporary suffix, then renames. Throws IoError / InvalidArgument.
void WriteSafetensors(const std::string& path, const TensorFile& file);

}  // namespace ness::host::nn
