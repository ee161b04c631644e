// SPDX-License-Identifier: MIT
// libjpeg decoding with warnings as errors (see jpeg_decoder.hpp). libjpeg reports errors by
// calling error_exit, which must not return: it longjmps back to Run(). Run() therefore keeps
// no C++ object of its own whose state changes between setjmp and longjmp; the output Mat lives
// in the caller and is only written through a pointer.
#include "libness/src/io/jpeg_decoder.hpp"

// clang-format off
#include <cstdio>  // jpeglib.h needs FILE and size_t first
#include <jpeglib.h>
// clang-format on

#include <csetjmp>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace ness::io {

namespace {

struct ErrorManager {
  jpeg_error_mgr pub;  // first member: libjpeg passes &pub as cinfo->err
  std::jmp_buf jump;
  bool strict;
  char message[JMSG_LENGTH_MAX];
};

extern "C" void OnJpegError(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<ErrorManager*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, err->message);
  std::longjmp(err->jump, 1);
}

// msg_level -1: a warning (corrupt data, decoding goes on); >= 0: trace messages.
extern "C" void OnJpegMessage(j_common_ptr cinfo, int msg_level) {
  if (msg_level >= 0) return;
  auto* err = reinterpret_cast<ErrorManager*>(cinfo->err);
  cinfo->err->num_warnings++;
  if (err->strict) {
    (*cinfo->err->format_message)(cinfo, err->message);
    std::longjmp(err->jump, 1);
  }
}

// The EXIF orientation (1..8), read as OpenCV reads it: from the first APP1 marker, 6 bytes
// ("Exif\0\0") skipped, a TIFF header, then tag 0x0112 of IFD0 as a 16-bit value. 1 when absent.
int ExifOrientation(const jpeg_decompress_struct& cinfo) {
  const jpeg_marker_struct* app1 = cinfo.marker_list;
  while (app1 != nullptr && app1->marker != JPEG_APP0 + 1) app1 = app1->next;
  if (app1 == nullptr || app1->data_length <= 6) return 1;
  const uint8_t* t = app1->data + 6;
  const size_t n = app1->data_length - 6;
  if (n < 8 || !((t[0] == 'I' && t[1] == 'I') || (t[0] == 'M' && t[1] == 'M'))) return 1;
  const bool le = t[0] == 'I';
  auto u16 = [&](size_t at) -> uint32_t {
    return le ? (uint32_t(t[at + 1]) << 8) | t[at] : (uint32_t(t[at]) << 8) | t[at + 1];
  };
  auto u32 = [&](size_t at) -> uint32_t {
    return le ? (u16(at + 2) << 16) | u16(at) : (u16(at) << 16) | u16(at + 2);
  };
  if (u16(2) != 0x2A) return 1;
  const size_t ifd = u32(4);
  if (ifd > n || n - ifd < 2) return 1;
  const size_t entries = u16(ifd);
  for (size_t e = 0; e < entries; ++e) {
    const size_t at = ifd + 2 + 12 * e;
    if (at > n || n - at < 12) return 1;
    if (u16(at) == 0x0112) return static_cast<int>(u16(at + 8));
  }
  return 1;
}

// cv::imdecode's EXIF handling: 2 mirrors, 3 rotates 180, 4 flips, 5 transposes, 6 rotates 90
// clockwise, 7 transposes and rotates 180, 8 rotates 90 counter-clockwise; others: unchanged.
void ApplyOrientation(int orientation, cv::Mat* image) {
  switch (orientation) {
    case 2:
      cv::flip(*image, *image, 1);
      break;
    case 3:
      cv::flip(*image, *image, -1);
      break;
    case 4:
      cv::flip(*image, *image, 0);
      break;
    case 5:
      cv::transpose(*image, *image);
      break;
    case 6:
      cv::transpose(*image, *image);
      cv::flip(*image, *image, 1);
      break;
    case 7:
      cv::transpose(*image, *image);
      cv::flip(*image, *image, -1);
      break;
    case 8:
      cv::transpose(*image, *image);
      cv::flip(*image, *image, 0);
      break;
    default:
      break;
  }
}

enum class Outcome { kDecoded, kFailed, kTooLarge, kUseOpenCv };

struct Job {
  const std::vector<uint8_t>* bytes;
  jpeg_decompress_struct cinfo;
  ErrorManager err;
  cv::Mat* image;
  int orientation;
  int64_t max_pixels;
  bool luminance_only;
  int64_t frame_width, frame_height;
};

Outcome Run(Job* job) {
  jpeg_decompress_struct* cinfo = &job->cinfo;
  if (setjmp(job->err.jump) != 0) return Outcome::kFailed;
  jpeg_create_decompress(cinfo);
  jpeg_mem_src(cinfo, job->bytes->data(), static_cast<unsigned long>(job->bytes->size()));
  jpeg_save_markers(cinfo, JPEG_APP0 + 1, 0xFFFF);
  jpeg_read_header(cinfo, TRUE);
  job->frame_width = cinfo->image_width;
  job->frame_height = cinfo->image_height;
  if (static_cast<double>(cinfo->image_width) * static_cast<double>(cinfo->image_height) >
      static_cast<double>(job->max_pixels)) {
    return Outcome::kTooLarge;
  }
  job->orientation = ExifOrientation(*cinfo);  // saved markers are freed by finish_decompress
  const bool own_tables =
      cinfo->ac_huff_tbl_ptrs[0] != nullptr || cinfo->ac_huff_tbl_ptrs[1] != nullptr ||
      cinfo->dc_huff_tbl_ptrs[0] != nullptr || cinfo->dc_huff_tbl_ptrs[1] != nullptr;
  if (!own_tables) return Outcome::kUseOpenCv;  // Motion-JPEG: OpenCV adds the standard tables
  const bool other = cinfo->num_components != 1 && cinfo->num_components != 3;
  if (other) {
    cinfo->out_color_space = JCS_CMYK;  // decoded for the check only, see DecodeJpeg
  } else if (cinfo->num_components == 1 || job->luminance_only) {
    cinfo->out_color_space = JCS_GRAYSCALE;
  } else {
    cinfo->out_color_space = JCS_EXT_BGR;
  }
  jpeg_start_decompress(cinfo);
  const int channels = cinfo->output_components;
  job->image->create(static_cast<int>(cinfo->output_height),
                     static_cast<int>(cinfo->output_width),
                     CV_MAKETYPE(CV_8U, channels));
  while (cinfo->output_scanline < cinfo->output_height) {
    JSAMPROW row = job->image->ptr<uint8_t>(static_cast<int>(cinfo->output_scanline));
    jpeg_read_scanlines(cinfo, &row, 1);
  }
  jpeg_finish_decompress(cinfo);
  return other ? Outcome::kUseOpenCv : Outcome::kDecoded;
}

}  // namespace

JpegDecodeResult DecodeJpeg(const std::vector<uint8_t>& bytes,
                            bool strict,
                            int64_t max_pixels,
                            bool luminance_only) {
  JpegDecodeResult result;
  cv::Mat image;
  Job job{};
  job.bytes = &bytes;
  job.image = &image;
  job.orientation = 1;
  job.max_pixels = max_pixels;
  job.luminance_only = luminance_only;
  job.cinfo.err = jpeg_std_error(&job.err.pub);
  job.err.pub.error_exit = OnJpegError;
  job.err.pub.emit_message = OnJpegMessage;
  job.err.strict = strict;
  job.err.message[0] = '\0';
  const Outcome outcome = Run(&job);
  jpeg_destroy_decompress(&job.cinfo);
  result.frame_width = job.frame_width;
  result.frame_height = job.frame_height;
  if (outcome == Outcome::kFailed) {
    result.error = job.err.message;
    return result;
  }
  if (outcome == Outcome::kTooLarge) {
    result.too_large = true;
    return result;
  }
  if (outcome == Outcome::kUseOpenCv) {
    // OpenCV throws for what it refuses (a frame over its own pixel limit, say): a failure.
    try {
      result.image = cv::imdecode(bytes, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
    } catch (const cv::Exception& e) {
      result.error = "OpenCV: " + e.err;
    }
    return result;
  }
  ApplyOrientation(job.orientation, &image);
  result.image = image;
  return result;
}

}  // namespace ness::io
