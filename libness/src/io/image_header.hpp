// SPDX-License-Identifier: MIT
// The image size a file declares in its header, read without decoding it: PNG (IHDR), JPEG
// (the SOFn frame header), PNM, BMP, TIFF (IFD0) and WebP (VP8, VP8L, VP8X), so that huge
// images can be refused before a decoder allocates them. Internal to libness.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ness::io {

struct ImageHeader {
  std::string format;     // "JPEG", "PNG", "BMP", "TIFF", "WebP", "PNM", or "image" (unknown)
  bool has_size = false;  // width and height were read from the header
  int64_t width = 0;
  int64_t height = 0;
};

// Never throws; a header too short or malformed to give a size leaves has_size false (the
// decoder then reports the problem).
ImageHeader ReadImageHeader(const std::vector<uint8_t>& bytes);

}  // namespace ness::io
