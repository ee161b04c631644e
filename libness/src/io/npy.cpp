// SPDX-License-Identifier: MIT
// .npy / .npz encoders (NumPy format 1.0; PKWARE APPNOTE zip, method 0 = stored).
#include "libness/src/io/npy.hpp"

#include <zlib.h>

#include <cstring>
#include <limits>

#include "ness/error.hpp"

namespace ness::io {

namespace {

void Put16(std::vector<uint8_t>& out, uint32_t v) {
  out.push_back(static_cast<uint8_t>(v & 0xff));
  out.push_back(static_cast<uint8_t>((v >> 8) & 0xff));
}

void Put32(std::vector<uint8_t>& out, uint32_t v) {
  Put16(out, v & 0xffff);
  Put16(out, v >> 16);
}

uint64_t Product(const std::vector<uint64_t>& shape) {
  uint64_t n = 1;
  for (uint64_t d : shape) n *= d;
  return n;
}

template <typename T>
NpyArray MakeArray(std::string name,
                   std::string descr,
                   std::vector<uint64_t> shape,
                   const std::vector<T>& values) {
  if (Product(shape) != values.size()) {
    throw InvalidArgument("npy array '" + name + "': shape holds " +
                          std::to_string(Product(shape)) + " elements, got " +
                          std::to_string(values.size()));
  }
  NpyArray a{std::move(name), std::move(descr), std::move(shape), {}};
  a.data.resize(values.size() * sizeof(T));  // x86/ARM hosts are little endian
  if (!values.empty()) std::memcpy(a.data.data(), values.data(), a.data.size());
  return a;
}

}  // namespace

NpyArray MakeFloatArray(std::string name,
                        std::vector<uint64_t> shape,
                        const std::vector<float>& values) {
  return MakeArray(std::move(name), "<f4", std::move(shape), values);
}

NpyArray MakeInt64Array(std::string name,
                        std::vector<uint64_t> shape,
                        const std::vector<int64_t>& values) {
  return MakeArray(std::move(name), "<i8", std::move(shape), values);
}

std::vector<uint8_t> EncodeNpy(const NpyArray& array) {
  std::string shape = "(";
  for (size_t i = 0; i < array.shape.size(); ++i) {
    shape += std::to_string(array.shape[i]);
    shape += (array.shape.size() == 1 || i + 1 < array.shape.size()) ? "," : "";
    if (i + 1 < array.shape.size()) shape += " ";
  }
  shape += ")";
  std::string header =
      "{'descr': '" + array.descr + "', 'fortran_order': False, 'shape': " + shape + ", }";
  const size_t preamble = 10;  // magic (6) + version (2) + header length (2)
  const size_t total = (preamble + header.size() + 1 + 63) / 64 * 64;
  header.append(total - preamble - header.size() - 1, ' ');
  header.push_back('\n');
  std::vector<uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
  Put16(out, static_cast<uint32_t>(header.size()));
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), array.data.begin(), array.data.end());
  return out;
}

std::vector<uint8_t> EncodeNpz(const std::vector<NpyArray>& arrays) {
  constexpr uint64_t kMax = std::numeric_limits<uint32_t>::max();
  constexpr uint32_t kDosTime = 0, kDosDate = (0 << 9) | (1 << 5) | 1;  // 1980-01-01 00:00
  std::vector<uint8_t> out, central;
  for (const auto& array : arrays) {
    const std::vector<uint8_t> npy = EncodeNpy(array);
    const std::string name = array.name + ".npy";
    if (npy.size() >= kMax || out.size() >= kMax) {
      throw InvalidArgument("npz entry '" + name + "' exceeds 4 GiB (ZIP64 is not supported)");
    }
    const uint32_t crc = static_cast<uint32_t>(
        crc32(crc32(0L, Z_NULL, 0), npy.data(), static_cast<uInt>(npy.size())));
    const auto offset = static_cast<uint32_t>(out.size());
    const auto size = static_cast<uint32_t>(npy.size());
    Put32(out, 0x04034b50);  // local file header
    Put16(out, 20);          // version needed: 2.0
    Put16(out, 0);           // flags
    Put16(out, 0);           // method: stored
    Put16(out, kDosTime);
    Put16(out, kDosDate);
    Put32(out, crc);
    Put32(out, size);  // compressed
    Put32(out, size);  // uncompressed
    Put16(out, static_cast<uint32_t>(name.size()));
    Put16(out, 0);  // extra field length
    out.insert(out.end(), name.begin(), name.end());
    out.insert(out.end(), npy.begin(), npy.end());

    Put32(central, 0x02014b50);  // central directory header
    Put16(central, 20);          // version made by
    Put16(central, 20);          // version needed
    Put16(central, 0);
    Put16(central, 0);
    Put16(central, kDosTime);
    Put16(central, kDosDate);
    Put32(central, crc);
    Put32(central, size);
    Put32(central, size);
    Put16(central, static_cast<uint32_t>(name.size()));
    Put16(central, 0);  // extra
    Put16(central, 0);  // comment
    Put16(central, 0);  // disk number
    Put16(central, 0);  // internal attributes
    Put32(central, 0);  // external attributes
    Put32(central, offset);
    central.insert(central.end(), name.begin(), name.end());
  }
  if (out.size() + central.size() >= kMax) {
    throw InvalidArgument("npz archive exceeds 4 GiB (ZIP64 is not supported)");
  }
  const auto central_offset = static_cast<uint32_t>(out.size());
  const auto central_size = static_cast<uint32_t>(central.size());
  out.insert(out.end(), central.begin(), central.end());
  Put32(out, 0x06054b50);  // end of central directory
  Put16(out, 0);
  Put16(out, 0);
  Put16(out, static_cast<uint32_t>(arrays.size()));
  Put16(out, static_cast<uint32_t>(arrays.size()));
  Put32(out, central_size);
  Put32(out, central_offset);
  Put16(out, 0);  // comment length
  return out;
}

}  // namespace ness::io
