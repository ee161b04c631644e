// SPDX-License-Identifier: MIT
// JPEG decoding with libjpeg directly, so that its warnings about corrupt data ("Corrupt JPEG
// data: premature end of data segment", "bad Huffman code", ...) can be errors: OpenCV only
// prints them and returns a partly grey image. Same library, settings and colour handling as
// OpenCV's decoder (8-bit BGR, or grey for one-component files; EXIF orientation applied as
// cv::imdecode does), hence the same pixels. Internal to libness.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ness::io {

struct JpegDecodeResult {
  cv::Mat image;           // empty on failure
  std::string error;       // libjpeg's (or OpenCV's) message when image is empty and !too_large
  bool too_large = false;  // the frame is over max_pixels: nothing was allocated for it
  int64_t frame_width = 0, frame_height = 0;  // from the frame header libjpeg read (pixels)
};

// Decodes `bytes`. strict: the first libjpeg warning ends decoding; otherwise warnings are
// ignored, as OpenCV does. The frame header libjpeg reads is checked against max_pixels (>= 1)
// before anything is allocated for the image: it can differ from the one a header scan finds
// in a damaged file. Files that OpenCV decodes its own way (four components: CMYK / YCCK;
// Motion-JPEG frames without Huffman tables) are checked by libjpeg in strict mode, then
// decoded by cv::imdecode.
// luminance_only: colour (three-component) files come out as 8-bit grey, libjpeg's own
// conversion (for YCbCr files the Y channel, no chroma work); others are unchanged.
JpegDecodeResult DecodeJpeg(const std::vector<uint8_t>& bytes,
                            bool strict,
                            int64_t max_pixels,
                            bool luminance_only = false);

}  // namespace ness::io
