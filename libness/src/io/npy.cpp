// SPDX-License-Identifier: MIT
// .npy encoder and decoder (NumPy format 1.0 and 2.0 headers; object arrays through pickle.hpp).
#include "libness/src/io/npy.hpp"

#include <climits>
#include <cstring>
#include <fstream>
#include <sstream>

#include "ness/error.hpp"

#include "libness/src/io/float16.hpp"
#include "libness/src/io/pickle.hpp"

namespace ness::io {

namespace {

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

// UTF-32LE code points -> UTF-8 (NumPy '<U' strings; trailing NULs are padding).
std::string Utf8FromUtf32(const char* p, size_t chars) {
  std::string out;
  for (size_t i = 0; i < chars; ++i) {
    uint32_t c;
    std::memcpy(&c, p + 4 * i, 4);
    if (c == 0) break;
    if (c < 0x80) {
      out += static_cast<char>(c);
    } else if (c < 0x800) {
      out += static_cast<char>(0xc0 | (c >> 6));
      out += static_cast<char>(0x80 | (c & 0x3f));
    } else if (c < 0x10000) {
      out += static_cast<char>(0xe0 | (c >> 12));
      out += static_cast<char>(0x80 | ((c >> 6) & 0x3f));
      out += static_cast<char>(0x80 | (c & 0x3f));
    } else {
      out += static_cast<char>(0xf0 | (c >> 18));
      out += static_cast<char>(0x80 | ((c >> 12) & 0x3f));
      out += static_cast<char>(0x80 | ((c >> 6) & 0x3f));
      out += static_cast<char>(0x80 | (c & 0x3f));
    }
  }
  return out;
}

template <typename T>
double Load(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return static_cast<double>(v);
}
struct NpyHeader {
  std::string descr;
  bool fortran = false;
  std::vector<int> shape;
  size_t data_offset = 0;
};

NpyHeader ParseHeader(const std::string& b, const std::string& what) {
  if (b.size() < 10 || b.compare(0, 6, "\x93NUMPY") != 0)
    throw IoError(what + " is not a .npy file");
  const int major = static_cast<unsigned char>(b[6]);
  size_t len = 0, start = 0;
  if (major == 1) {
    len = static_cast<unsigned char>(b[8]) | (static_cast<unsigned char>(b[9]) << 8);
    start = 10;
  } else {
    if (b.size() < 12) throw IoError(what + ": truncated .npy header");
    for (int k = 0; k < 4; ++k)
      len |= static_cast<size_t>(static_cast<unsigned char>(b[8 + k])) << (8 * k);
    start = 12;
  }
  if (start + len > b.size()) throw IoError(what + ": truncated .npy header");
  const std::string h = b.substr(start, len);
  NpyHeader out;
  out.data_offset = start + len;
  // The header is a Python dict literal, e.g. {'descr': '<f8', 'fortran_order': False,
  // 'shape': (3, 4), }: each value must have the form NumPy writes.
  auto value_at = [&](const std::string& key) {
    const size_t k = h.find("'" + key + "'");
    if (k == std::string::npos) throw IoError(what + ": .npy header lacks '" + key + "'");
    size_t p = h.find_first_not_of(' ', k + key.size() + 2);
    if (p == std::string::npos || h[p] != ':') {
      throw IoError(what + ": malformed .npy header (no ':' after '" + key + "')");
    }
    p = h.find_first_not_of(' ', p + 1);
    if (p == std::string::npos) throw IoError(what + ": malformed .npy header ('" + key + "')");
    return p;
  };
  size_t p = value_at("descr");
  const size_t close = h[p] == '\'' ? h.find('\'', p + 1) : std::string::npos;
  if (close == std::string::npos) throw IoError(what + ": unsupported .npy dtype (not a string)");
  out.descr = h.substr(p + 1, close - p - 1);
  p = value_at("fortran_order");
  if (h.compare(p, 4, "True") == 0) {
    out.fortran = true;
  } else if (h.compare(p, 5, "False") != 0) {
    throw IoError(what + ": malformed .npy header ('fortran_order' is not True or False)");
  }
  p = value_at("shape");
  const size_t end = h[p] == '(' ? h.find(')', p) : std::string::npos;
  if (end == std::string::npos) throw IoError(what + ": malformed .npy header ('shape')");
  const std::string dims = h.substr(p + 1, end - p - 1);
  std::stringstream ds(dims);
  std::string tok;
  while (std::getline(ds, tok, ',')) {
    const size_t first = tok.find_first_not_of(' ');
    if (first == std::string::npos) continue;
    const size_t last = tok.find_last_not_of(' ');
    const std::string digits = tok.substr(first, last - first + 1);
    if (digits.empty() || digits.size() > 10 ||
        digits.find_first_not_of("0123456789") != std::string::npos ||
        std::stoll(digits) > INT_MAX) {
      throw IoError(what + ": .npy shape entry '" + digits + "' is not an integer in [0, 2^31)");
    }
    out.shape.push_back(std::stoi(digits));
  }
  return out;
}

}  // namespace

NpyArray MakeFloatArray(std::string name,
                        std::vector<uint64_t> shape,
                        const std::vector<float>& values) {
  return MakeArray(std::move(name), "<f4", std::move(shape), values);
}

NpyArray MakeHalfArray(std::string name,
                       std::vector<uint64_t> shape,
                       const std::vector<float>& values) {
  std::vector<uint16_t> half(values.size());
  for (size_t i = 0; i < values.size(); ++i) half[i] = FloatToHalf(values[i]);
  return MakeArray(std::move(name), "<f2", std::move(shape), half);
}

NpyArray MakeDoubleArray(std::string name,
                         std::vector<uint64_t> shape,
                         const std::vector<double>& values) {
  return MakeArray(std::move(name), "<f8", std::move(shape), values);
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
  out.push_back(static_cast<uint8_t>(header.size() & 0xff));  // header length, little endian
  out.push_back(static_cast<uint8_t>(header.size() >> 8));
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), array.data.begin(), array.data.end());
  return out;
}

std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open '" + path + "'");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Decodes `count` elements of dtype `descr` ('<f8', '|u1', '<U12', '|S5', '|b1', ...) from raw
// little-endian bytes into out->data (numbers) or out->strings (string dtypes).
void DecodeNpyElements(const std::string& raw,
                       const std::string& descr,
                       size_t count,
                       const std::string& what,
                       DecodedNpyArray* out) {
  if (descr.size() < 3) throw IoError(what + ": unsupported dtype '" + descr + "'");
  const char order = descr[0], kind = descr[1];
  const std::string digits = descr.substr(2);
  // At most 6 digits: no supported item is larger (and std::stoul cannot overflow).
  if (digits.size() > 6 || digits.find_first_not_of("0123456789") != std::string::npos) {
    throw IoError(what + ": unsupported dtype '" + descr + "'");
  }
  const size_t n = std::stoul(digits);
  if (order == '>' && n > 1) {
    throw IoError(what + ": big-endian dtype '" + descr + "' is not supported");
  }
  const size_t size = kind == 'U' ? 4 * n : n;
  if (size == 0 || raw.size() / size < count) throw IoError(what + ": array data is truncated");
  out->data.clear();
  out->strings.clear();
  if (kind == 'U' || kind == 'S') {
    for (size_t i = 0; i < count; ++i) {
      const char* p = raw.data() + i * size;
      if (kind == 'U') {
        out->strings.push_back(Utf8FromUtf32(p, n));
      } else {
        out->strings.emplace_back(p, strnlen(p, n));
      }
    }
    return;
  }
  out->data.resize(count);
  for (size_t i = 0; i < count; ++i) {
    const char* p = raw.data() + i * size;
    double v;
    if (kind == 'f' && n == 8) {
      v = Load<double>(p);
    } else if (kind == 'f' && n == 4) {
      v = Load<float>(p);
    } else if (kind == 'i' && n == 1) {
      v = Load<int8_t>(p);
    } else if (kind == 'i' && n == 2) {
      v = Load<int16_t>(p);
    } else if (kind == 'i' && n == 4) {
      v = Load<int32_t>(p);
    } else if (kind == 'i' && n == 8) {
      v = Load<int64_t>(p);
    } else if ((kind == 'u' || kind == 'b') && n == 1) {
      v = Load<uint8_t>(p);
    } else if (kind == 'u' && n == 2) {
      v = Load<uint16_t>(p);
    } else if (kind == 'u' && n == 4) {
      v = Load<uint32_t>(p);
    } else if (kind == 'u' && n == 8) {
      v = Load<uint64_t>(p);
    } else {
      throw IoError(what + ": unsupported dtype '" + descr + "'");
    }
    out->data[i] = v;
  }
}

size_t NpyElementCount(const std::vector<int>& shape, size_t limit, const std::string& what) {
  size_t count = 1;
  for (int d : shape) {
    if (d < 0) throw IoError(what + ": negative array dimension");
    if (d == 0) return 0;
    if (count > limit / static_cast<size_t>(d)) {
      throw IoError(what + ": the array's shape holds more elements than its data");
    }
    count *= static_cast<size_t>(d);
  }
  return count;
}

NpyContent ParseNpy(const std::string& b, const std::string& what) {
  const NpyHeader h = ParseHeader(b, what);
  if (h.fortran) throw IoError(what + ": Fortran-order arrays are not supported");
  // Every element takes at least one byte of the file.
  const size_t count = NpyElementCount(h.shape, b.size(), what);
  if (h.descr.find('O') == std::string::npos) {
    NpyContent c;
    c.array.shape = h.shape;
    std::string descr = h.descr;
    if (descr[0] == '=') descr[0] = '<';
    DecodeNpyElements(b.substr(h.data_offset), descr, count, what, &c.array);
    return c;
  }
  NpyContent c = ParsePickledObjectArray(b.substr(h.data_offset), what);
  if (c.objects.size() != count) {
    throw IoError(what + ": object array holds " + std::to_string(c.objects.size()) +
                  " elements, its shape " + std::to_string(count));
  }
  return c;
}

DecodedNpyArray ReadNpyArray(const std::string& path) {
  NpyContent c = ParseNpy(ReadFileBytes(path), "'" + path + "'");
  if (c.is_object) throw IoError("'" + path + "' holds pickled objects, not a numeric array");
  if (!c.array.strings.empty()) throw IoError("'" + path + "' holds strings, not numbers");
  return std::move(c.array);
}

std::map<std::string, DecodedNpyArray> ReadNpyPickledDict(const std::string& path) {
  const std::string b = ReadFileBytes(path);
  const NpyHeader h = ParseHeader(b, "'" + path + "'");
  if (h.descr.find('O') == std::string::npos) {
    throw IoError("'" + path + "' holds a numeric array, not a pickled dict");
  }
  return ParsePickledArrayDict(b.substr(h.data_offset), "'" + path + "'");
}

}  // namespace ness::io
