// SPDX-License-Identifier: MIT
// Fuzzes image loading: the header reader that checks the declared size before decoding (PNG,
// JPEG, PNM, BMP, TIFF, WebP), then LoadImage (strict libjpeg decoding for JPEG, OpenCV for the
// others) under a 2^20-pixel limit, strict and with --accept-corrupt.
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "ness/image_input.hpp"

#include "fuzz/fuzz_util.hpp"
#include "libness/src/io/image_header.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const ness::io::ImageHeader header =
      ness::io::ReadImageHeader(std::vector<uint8_t>(data, data + size));
  if (header.has_size && (header.width < 0 || header.height < 0)) std::abort();
  const std::string path = ness::fuzz::WriteScratch("image", data, size);
  ness::ImageLoadOptions options;
  options.max_pixels = 1 << 20;
  cv::Mat image;
  if (ness::fuzz::Parses([&] { image = ness::LoadImage(path, options); })) {
    if (image.empty() || static_cast<long long>(image.total()) > options.max_pixels) std::abort();
  }
  options.accept_corrupt = true;
  ness::fuzz::Parses([&] { (void)ness::LoadImage(path, options); });
  return 0;
}
