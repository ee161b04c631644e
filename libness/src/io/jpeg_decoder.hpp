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

// Decodes `bytes`. strict: the first libjpeg warning ends decoding; otherwise warnings are
// ignored, as OpenCV does. On failure returns an empty Mat and sets *error to libjpeg's message.
// Files that OpenCV decodes its own way (four components: CMYK / YCCK; Motion-JPEG frames
// without Huffman tables) are checked by libjpeg in strict mode, then decoded by cv::imdecode.
cv::Mat DecodeJpeg(const std::vector<uint8_t>& bytes, bool strict, std::string* error);

}  // namespace ness::io
