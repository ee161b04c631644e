// SPDX-License-Identifier: MIT
// .npz encoder and decoder (PKWARE APPNOTE zip: method 0 = stored when writing; stored or
// 8 = deflate when reading).
#include "libness/src/io/npz.hpp"

#include <zlib.h>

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

uint32_t Le32(const std::string& b, size_t at) {
  uint32_t v = 0;
  for (int k = 0; k < 4; ++k)
    v |= static_cast<uint32_t>(static_cast<unsigned char>(b[at + k])) << (8 * k);
  return v;
}

uint32_t Le16(const std::string& b, size_t at) {
  return static_cast<unsigned char>(b[at]) | (static_cast<unsigned char>(b[at + 1]) << 8);
}

std::string Inflate(const std::string& in, size_t out_size, const std::string& what) {
  std::string out(out_size, '\0');
  z_stream z{};
  if (inflateInit2(&z, -MAX_WBITS) != Z_OK) throw IoError(what + ": zlib initialisation failed");
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  z.avail_in = static_cast<uInt>(in.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int rc = inflate(&z, Z_FINISH);
  const size_t produced = out.size() - z.avail_out;
  inflateEnd(&z);
  if (rc != Z_STREAM_END || produced != out_size) {
    throw IoError(what + ": corrupt deflate data (zlib code " + std::to_string(rc) + ")");
  }
  return out;
}

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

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

std::map<std::string, std::string> ReadNpzEntries(const std::string& path) {
  const std::string b = ReadFileBytes(path);
  const std::string what = "'" + path + "'";
  // End of central directory: the last "PK\5\6" within the final 64 KiB + 22 bytes.
  size_t eocd = std::string::npos;
  for (size_t k = b.size() >= 22 ? b.size() - 22 : std::string::npos;
       k != std::string::npos && b.size() - k <= 65557;
       k = k == 0 ? std::string::npos : k - 1) {
    if (b.compare(k, 4, "PK\x05\x06") == 0) {
      eocd = k;
      break;
    }
  }
  if (eocd == std::string::npos) throw IoError(what + " is not a .npz (zip) archive");
  const size_t entries = Le16(b, eocd + 10);
  size_t cd = Le32(b, eocd + 16);
  if (Le32(b, eocd + 16) == 0xffffffffu) throw IoError(what + ": ZIP64 archives are not supported");
  std::map<std::string, std::string> out;
  for (size_t e = 0; e < entries; ++e) {
    if (cd + 46 > b.size() || b.compare(cd, 4, "PK\x01\x02") != 0)
      throw IoError(what + ": corrupt zip central directory");
    const uint32_t method = Le16(b, cd + 10), crc = Le32(b, cd + 16);
    const size_t csize = Le32(b, cd + 20), usize = Le32(b, cd + 24);
    const size_t nlen = Le16(b, cd + 28), xlen = Le16(b, cd + 30), clen = Le16(b, cd + 32);
    const size_t local = Le32(b, cd + 42);
    if (cd + 46 + nlen > b.size()) throw IoError(what + ": corrupt zip central directory");
    const std::string name = b.substr(cd + 46, nlen);
    cd += 46 + nlen + xlen + clen;
    const std::string where = what + " entry '" + name + "'";
    if (csize == 0xffffffffu || usize == 0xffffffffu || local == 0xffffffffu)
      throw IoError(where + ": ZIP64 entries are not supported");
    if (local + 30 > b.size() || b.compare(local, 4, "PK\x03\x04") != 0)
      throw IoError(where + ": corrupt local header");
    const size_t data = local + 30 + Le16(b, local + 26) + Le16(b, local + 28);
    if (data + csize > b.size()) throw IoError(where + ": truncated");
    const std::string packed = b.substr(data, csize);
    std::string raw;
    if (method == 0) {
      raw = packed;
    } else if (method == 8) {
      // Deflate expands at most 1032-fold: a larger stated size is corrupt, and is not
      // allocated.
      if (usize / 1032 > csize + 1) throw IoError(where + ": corrupt sizes");
      raw = Inflate(packed, usize, where);
    } else {
      throw IoError(where + ": unsupported zip compression method " + std::to_string(method));
    }
    if (raw.size() != usize) throw IoError(where + ": size mismatch");
    const uLong got =
        crc32(0L, reinterpret_cast<const Bytef*>(raw.data()), static_cast<uInt>(raw.size()));
    if (got != crc) throw IoError(where + ": CRC mismatch (corrupt archive)");
    std::string key = name;
    if (EndsWith(key, ".npy")) key.resize(key.size() - 4);
    out[key] = std::move(raw);
  }
  return out;
}

}  // namespace ness::io
