// SPDX-License-Identifier: MIT
// Safetensors parsing with full header validation before any data access, and atomic writing.
#include "host/nn/safetensors.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <utility>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "safetensors data is little-endian; this reader assumes a little-endian host");

namespace ness::host::nn {
namespace {

using Json = nlohmann::json;

constexpr uint64_t kMaxFileBytes = uint64_t(1) << 32;  // 4 GiB: far above any U-Net checkpoint
constexpr uint64_t kMaxDim = uint64_t(1) << 40;

[[noreturn]] void Fail(const std::string& name, const std::string& problem) {
  throw IoError("safetensors file '" + name + "': " + problem);
}

size_t ElementBytes(DType dtype) { return dtype == DType::kF32 ? 4 : 8; }

bool ParseDType(const std::string& s, DType* dtype) {
  if (s == "F32") {
    *dtype = DType::kF32;
    return true;
  }
  if (s == "I64") {
    *dtype = DType::kI64;
    return true;
  }
  return false;
}

struct Entry {
  std::string name;
  DType dtype;
  std::vector<int64_t> shape;
  uint64_t begin;
  uint64_t end;
};

Json ParseHeaderJson(const uint8_t* begin, const uint8_t* end, const std::string& name) {
  std::set<std::string> top_keys;
  std::string duplicate;
  bool too_deep = false;
  // Only depth <= 2 containers exist in a valid header (file object > tensor object > shape).
  // The callback records a problem and discards the value instead of throwing: an exception
  // thrown through nlohmann's callback parser ends in std::terminate (a header naming a tensor
  // twice aborted the process; docs/reliability.md, section Fuzzing).
  auto callback = [&](int depth, Json::parse_event_t event, Json& parsed) {
    if (too_deep || !duplicate.empty()) return false;
    if ((event == Json::parse_event_t::object_start || event == Json::parse_event_t::array_start) &&
        depth > 2) {
      too_deep = true;
      return false;
    }
    if (event == Json::parse_event_t::key && depth == 1) {
      const std::string key = parsed.get<std::string>();
      if (!top_keys.insert(key).second) {
        duplicate = key;
        return false;
      }
    }
    return true;
  };
  Json header;
  try {
    header = Json::parse(begin, end, callback);
  } catch (const Json::exception& e) {
    Fail(name, std::string("header is not valid JSON: ") + e.what());
  }
  if (too_deep) Fail(name, "header JSON is nested deeper than a safetensors header can be");
  if (!duplicate.empty()) Fail(name, "header names tensor '" + duplicate + "' twice");
  return header;
}

std::vector<Entry> ValidateHeader(const Json& header,
                                  uint64_t data_bytes,
                                  const std::string& name,
                                  std::map<std::string, std::string>* metadata) {
  if (!header.is_object()) Fail(name, "header JSON is not an object");
  std::vector<Entry> entries;
  for (const auto& [key, value] : header.items()) {
    if (key == "__metadata__") {
      if (!value.is_object()) Fail(name, "__metadata__ is not an object");
      for (const auto& [mk, mv] : value.items()) {
        if (!mv.is_string()) Fail(name, "__metadata__ value of '" + mk + "' is not a string");
        (*metadata)[mk] = mv.get<std::string>();
      }
      continue;
    }
    const std::string where = "tensor '" + key + "': ";
    if (!value.is_object()) Fail(name, where + "entry is not an object");
    for (const auto& [field, unused] : value.items()) {
      (void)unused;
      if (field != "dtype" && field != "shape" && field != "data_offsets")
        Fail(name, where + "unknown field '" + field + "'");
    }
    if (!value.contains("dtype") || !value.contains("shape") || !value.contains("data_offsets"))
      Fail(name, where + "needs dtype, shape and data_offsets");
    Entry e;
    e.name = key;
    const Json& dtype = value.at("dtype");
    if (!dtype.is_string()) Fail(name, where + "dtype is not a string");
    if (!ParseDType(dtype.get<std::string>(), &e.dtype))
      Fail(name, where + "unsupported dtype " + dtype.dump() + " (only F32 and I64 are supported)");
    const Json& shape = value.at("shape");
    if (!shape.is_array()) Fail(name, where + "shape is not an array");
    uint64_t count = 1;
    for (const Json& d : shape) {
      if (!d.is_number_unsigned()) Fail(name, where + "shape entry " + d.dump() + " is not >= 0");
      const uint64_t dim = d.get<uint64_t>();
      if (dim > kMaxDim) Fail(name, where + "shape entry " + d.dump() + " is too large");
      if (dim != 0 && count > data_bytes / dim + 1) Fail(name, where + "shape overflows the file");
      count *= dim;
      e.shape.push_back(static_cast<int64_t>(dim));
    }
    const Json& offsets = value.at("data_offsets");
    if (!offsets.is_array() || offsets.size() != 2 || !offsets[0].is_number_unsigned() ||
        !offsets[1].is_number_unsigned())
      Fail(name, where + "data_offsets is not a pair of integers >= 0");
    e.begin = offsets[0].get<uint64_t>();
    e.end = offsets[1].get<uint64_t>();
    if (e.begin > e.end)
      Fail(name,
           where + "data_offsets [" + std::to_string(e.begin) + ", " + std::to_string(e.end) +
               "] are reversed");
    if (e.end > data_bytes)
      Fail(name,
           where + "data_offsets end " + std::to_string(e.end) + " is past the end of the data (" +
               std::to_string(data_bytes) + " bytes)");
    const uint64_t expected = count * ElementBytes(e.dtype);  // count <= data_bytes + 1: no wrap
    if (count > data_bytes || expected != e.end - e.begin)
      Fail(name,
           where + "shape and dtype need " + std::to_string(count) + " x " +
               std::to_string(ElementBytes(e.dtype)) + " bytes but data_offsets span " +
               std::to_string(e.end - e.begin));
    entries.push_back(std::move(e));
  }
  // The data must be covered exactly: sorted by offset, no overlap, no hole.
  std::vector<const Entry*> order;
  for (const auto& e : entries) order.push_back(&e);
  std::sort(order.begin(), order.end(), [](const Entry* a, const Entry* b) {
    return a->begin != b->begin ? a->begin < b->begin : a->end < b->end;
  });
  uint64_t cursor = 0;
  for (const Entry* e : order) {
    if (e->begin < cursor)
      Fail(name, "tensor '" + e->name + "' overlaps the previous tensor's data");
    if (e->begin > cursor)
      Fail(name,
           "bytes [" + std::to_string(cursor) + ", " + std::to_string(e->begin) +
               ") before tensor '" + e->name + "' belong to no tensor");
    cursor = e->end;
  }
  if (cursor != data_bytes)
    Fail(name,
         "the last " + std::to_string(data_bytes - cursor) + " data bytes belong to no tensor");
  return entries;
}

}  // namespace

const char* DTypeName(DType dtype) { return dtype == DType::kF32 ? "F32" : "I64"; }

namespace {
// A tensor of `dtype` whose values are `values`, or zeros when `values` is empty.
template <typename V>
HostTensor MakeTensor(DType dtype,
                      std::vector<int64_t> shape,
                      std::vector<V> values,
                      std::vector<V> HostTensor::*member) {
  HostTensor t;
  t.dtype = dtype;
  t.shape = std::move(shape);
  t.*member = std::move(values);
  if ((t.*member).empty()) (t.*member).assign(static_cast<size_t>(t.NumElements()), V(0));
  return t;
}
}  // namespace

HostTensor HostTensor::F32(std::vector<int64_t> shape, std::vector<float> values) {
  return MakeTensor(DType::kF32, std::move(shape), std::move(values), &HostTensor::f32);
}

HostTensor HostTensor::I64(std::vector<int64_t> shape, std::vector<int64_t> values) {
  return MakeTensor(DType::kI64, std::move(shape), std::move(values), &HostTensor::i64);
}

int64_t HostTensor::NumElements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::string HostTensor::ShapeString() const {
  std::ostringstream out;
  out << "[";
  for (size_t i = 0; i < shape.size(); ++i) out << (i ? ", " : "") << shape[i];
  out << "]";
  return out.str();
}

TensorFile ParseSafetensors(const std::vector<uint8_t>& bytes, const std::string& name) {
  if (bytes.size() < 8)
    Fail(name,
         "is " + std::to_string(bytes.size()) + " bytes, shorter than the 8-byte header length");
  uint64_t header_len = 0;
  for (int i = 7; i >= 0; --i) header_len = (header_len << 8) | bytes[i];
  const uint64_t available = bytes.size() - 8;
  if (header_len > available)
    Fail(name,
         "header length " + std::to_string(header_len) + " exceeds the " +
             std::to_string(available) + " bytes after it");
  if (header_len > kMaxSafetensorsHeaderBytes)
    Fail(name,
         "header length " + std::to_string(header_len) + " exceeds the limit of " +
             std::to_string(kMaxSafetensorsHeaderBytes) + " bytes");
  if (header_len < 2) Fail(name, "header length " + std::to_string(header_len) + " is too short");
  const uint8_t* header_begin = bytes.data() + 8;
  const uint8_t* data = header_begin + header_len;
  if (header_begin[0] != '{') Fail(name, "header does not start with '{'");
  const Json header = ParseHeaderJson(header_begin, data, name);
  TensorFile file;
  const std::vector<Entry> entries =
      ValidateHeader(header, available - header_len, name, &file.metadata);
  for (const Entry& e : entries) {
    HostTensor t;
    t.dtype = e.dtype;
    t.shape = e.shape;
    const size_t count = static_cast<size_t>((e.end - e.begin) / ElementBytes(e.dtype));
    if (e.dtype == DType::kF32) {
      t.f32.resize(count);
      if (count) std::memcpy(t.f32.data(), data + e.begin, count * 4);
    } else {
      t.i64.resize(count);
      if (count) std::memcpy(t.i64.data(), data + e.begin, count * 8);
    }
    file.tensors.emplace(e.name, std::move(t));
  }
  return file;
}

TensorFile ReadSafetensors(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) Fail(path, "does not exist or is not a file");
  const uint64_t size = std::filesystem::file_size(path, ec);
  if (ec) Fail(path, "cannot get its size: " + ec.message());
  if (size > kMaxFileBytes) Fail(path, "is larger than 4 GiB");
  std::ifstream in(path, std::ios::binary);
  if (!in) Fail(path, "cannot be opened for reading");
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  if (size) in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size));
  if (!in || static_cast<uint64_t>(in.gcount()) != size) Fail(path, "read failed");
  return ParseSafetensors(bytes, path);
}

std::vector<uint8_t> SerializeSafetensors(const TensorFile& file) {
  Json header = Json::object();
  uint64_t offset = 0;
  for (const auto& [name, t] : file.tensors) {
    if (name == "__metadata__")
      throw InvalidArgument("safetensors: a tensor may not be named __metadata__");
    for (int64_t d : t.shape)
      if (d < 0)
        throw InvalidArgument("safetensors: tensor '" + name + "' has a negative dimension");
    const size_t have = t.dtype == DType::kF32 ? t.f32.size() : t.i64.size();
    if (static_cast<int64_t>(have) != t.NumElements())
      throw InvalidArgument("safetensors: tensor '" + name + "' of shape " + t.ShapeString() +
                            " holds " + std::to_string(have) + " values");
    const uint64_t bytes = have * ElementBytes(t.dtype);
    header[name] = {{"dtype", DTypeName(t.dtype)},
                    {"shape", t.shape},
                    {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
  }
  if (!file.metadata.empty()) header["__metadata__"] = file.metadata;
  std::string text = header.dump();
  while (text.size() % 8 != 0) text.push_back(' ');
  std::vector<uint8_t> out(8 + text.size() + offset);
  uint64_t len = text.size();
  for (int i = 0; i < 8; ++i) out[i] = static_cast<uint8_t>(len >> (8 * i));
  std::memcpy(out.data() + 8, text.data(), text.size());
  uint8_t* data = out.data() + 8 + text.size();
  for (const auto& [name, t] : file.tensors) {
    (void)name;
    // memcpy with a null source is undefined even for 0 bytes (empty tensors): skip those.
    if (t.dtype == DType::kF32) {
      if (!t.f32.empty()) std::memcpy(data, t.f32.data(), t.f32.size() * 4);
      data += t.f32.size() * 4;
    } else {
      if (!t.i64.empty()) std::memcpy(data, t.i64.data(), t.i64.size() * 8);
      data += t.i64.size() * 8;
    }
  }
  return out;
}

void WriteSafetensors(const std::string& path, const TensorFile& file) {
  const std::vector<uint8_t> bytes = SerializeSafetensors(file);
  // Into an existing folder only (a checkpoint path naming a folder that is not there is a
  // mistake).
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
    throw IoError("safetensors file '" + path + "': no folder '" + parent.string() + "'");
  try {
    io::WriteFileAtomic(path, bytes);
  } catch (const IoError& e) {
    throw IoError("safetensors file '" + path + "': " + e.what());
  }
}

}  // namespace ness::host::nn
