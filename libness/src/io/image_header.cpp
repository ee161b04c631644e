// SPDX-License-Identifier: MIT
// Image sizes from file headers (see image_header.hpp). Every read is bounds-checked: the
// bytes come from untrusted files.
#include "libness/src/io/image_header.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>

namespace ness::io {

namespace {

class Bytes {
 public:
  explicit Bytes(const std::vector<uint8_t>& b) : b_(b) {}
  bool Has(size_t at, size_t n) const { return at <= b_.size() && n <= b_.size() - at; }
  uint32_t Be16(size_t at) const { return (uint32_t(b_[at]) << 8) | b_[at + 1]; }
  uint32_t Be32(size_t at) const { return (Be16(at) << 16) | Be16(at + 2); }
  uint32_t Le16(size_t at) const { return (uint32_t(b_[at + 1]) << 8) | b_[at]; }
  uint32_t Le32(size_t at) const { return (Le16(at + 2) << 16) | Le16(at); }
  uint32_t Le24(size_t at) const { return Le16(at) | (uint32_t(b_[at + 2]) << 16); }
  uint8_t operator[](size_t at) const { return b_[at]; }
  size_t size() const { return b_.size(); }
  bool Starts(const char* s, size_t n, size_t at = 0) const {
    if (!Has(at, n)) return false;
    for (size_t i = 0; i < n; ++i)
      if (b_[at + i] != static_cast<uint8_t>(s[i])) return false;
    return true;
  }

 private:
  const std::vector<uint8_t>& b_;
};

void Set(ImageHeader* h, int64_t width, int64_t height) {
  h->has_size = true;
  h->width = width;
  h->height = height;
}

// Markers from SOI up to the first frame header (SOF0..SOF15 but DHT C4, JPG C8, DAC CC).
void ReadJpeg(const Bytes& b, ImageHeader* h) {
  size_t i = 2;
  while (b.Has(i, 4)) {
    if (b[i] != 0xFF || b[i + 1] == 0x00) {
      // Extraneous bytes before a marker: libjpeg skips them (with a warning) and reads the
      // frame header behind them, so this reader does too.
      ++i;
      continue;
    }
    const uint8_t marker = b[i + 1];
    if (marker == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (marker == 0xD8 || marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {
      i += 2;  // no length field
      continue;
    }
    if (marker == 0xDA || marker == 0xD9) return;  // scan data or end before any frame header
    const size_t length = b.Be16(i + 2);
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC) {
      if (!b.Has(i + 4, 5)) return;
      const uint32_t height = b.Be16(i + 5), width = b.Be16(i + 7);
      if (height != 0) Set(h, width, height);  // 0: the height follows in a DNL marker
      return;
    }
    // A length below 2 (counting itself) is damage; libjpeg skips such a segment's length
    // field only and reads on, and so does this reader.
    i += 2 + std::max<size_t>(length, 2);
  }
}

void ReadPnm(const Bytes& b, ImageHeader* h) {
  size_t i = 2;
  int64_t dims[2] = {-1, -1};
  for (int64_t& d : dims) {
    while (i < b.size() && (std::isspace(b[i]) || b[i] == '#')) {
      if (b[i] == '#') {
        while (i < b.size() && b[i] != '\n') ++i;
      } else {
        ++i;
      }
    }
    if (i >= b.size() || !std::isdigit(b[i])) return;
    d = 0;
    while (i < b.size() && std::isdigit(b[i]) && d < 1000000000) d = d * 10 + (b[i++] - '0');
  }
  Set(h, dims[0], dims[1]);
}

void ReadTiff(const Bytes& b, ImageHeader* h) {
  const bool le = b[0] == 'I';
  auto u16 = [&](size_t at) { return le ? b.Le16(at) : b.Be16(at); };
  auto u32 = [&](size_t at) { return le ? b.Le32(at) : b.Be32(at); };
  if (!b.Has(0, 8) || u16(2) != 42) return;  // BigTIFF (43) is left to the decoder
  const size_t ifd = u32(4);
  if (!b.Has(ifd, 2)) return;
  const size_t count = u16(ifd);
  int64_t width = -1, height = -1;
  for (size_t e = 0; e < count; ++e) {
    const size_t at = ifd + 2 + 12 * e;
    if (!b.Has(at, 12)) return;
    const uint32_t tag = u16(at), type = u16(at + 2);
    const int64_t value = type == 3 ? u16(at + 8) : type == 4 ? u32(at + 8) : -1;
    if (tag == 256) width = value;
    if (tag == 257) height = value;
  }
  if (width >= 0 && height >= 0) Set(h, width, height);
}

void ReadWebp(const Bytes& b, ImageHeader* h) {
  if (b.Starts("VP8 ", 4, 12) && b.Has(26, 4) && b[23] == 0x9D && b[24] == 0x01 && b[25] == 0x2A) {
    Set(h, b.Le16(26) & 0x3FFF, b.Le16(28) & 0x3FFF);
  } else if (b.Starts("VP8L", 4, 12) && b.Has(21, 4) && b[20] == 0x2F) {
    const uint32_t bits = b.Le32(21);
    Set(h, (bits & 0x3FFF) + 1, ((bits >> 14) & 0x3FFF) + 1);
  } else if (b.Starts("VP8X", 4, 12) && b.Has(24, 6)) {
    Set(h, int64_t(b.Le24(24)) + 1, int64_t(b.Le24(27)) + 1);
  }
}

}  // namespace

ImageHeader ReadImageHeader(const std::vector<uint8_t>& bytes) {
  const Bytes b(bytes);
  ImageHeader h;
  h.format = "image";
  if (b.Has(0, 3) && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) {
    h.format = "JPEG";
    ReadJpeg(b, &h);
  } else if (b.Starts("\x89PNG\r\n\x1A\n", 8)) {
    h.format = "PNG";
    if (b.Has(16, 8)) Set(&h, b.Be32(16), b.Be32(20));
  } else if (b.Starts("BM", 2)) {
    h.format = "BMP";
    if (b.Has(14, 4) && b.Le32(14) >= 40 && b.Has(18, 8)) {
      Set(&h,
          std::llabs(static_cast<int32_t>(b.Le32(18))),
          std::llabs(static_cast<int32_t>(b.Le32(22))));  // negative height: top-down rows
    } else if (b.Has(14, 4) && b.Le32(14) == 12 && b.Has(18, 4)) {
      Set(&h, b.Le16(18), b.Le16(20));  // OS/2 BITMAPCOREHEADER
    }
  } else if (b.Starts("II*\0", 4) || b.Starts("MM\0*", 4)) {
    h.format = "TIFF";
    ReadTiff(b, &h);
  } else if (b.Starts("RIFF", 4) && b.Starts("WEBP", 4, 8)) {
    h.format = "WebP";
    ReadWebp(b, &h);
  } else if (b.Has(0, 2) && b[0] == 'P' && b[1] >= '1' && b[1] <= '7') {
    h.format = "PNM";
    if (b[1] != '7') ReadPnm(b, &h);  // P7 (PAM) has WIDTH / HEIGHT lines; left to the decoder
  }
  return h;
}

}  // namespace ness::io
