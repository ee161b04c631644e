// SPDX-License-Identifier: MIT
// Finding and loading the images of a collection: image files, directories searched
// recursively by extension, and list files (one path per line, relative to a root). Every
// problem with one image (missing, unreadable, empty, truncated, 0 x 0, not an image) is
// reported for that image alone, with a message naming the file and the reason.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ness {

// Image extensions searched in directories, compared case-insensitively:
// jpg jpeg png ppm pgm pbm pnm bmp tif tiff webp.
bool HasImageExtension(const std::string& path);
// List-file extensions (an INPUT with one of these is read as a list): txt lst list.
bool HasListExtension(const std::string& path);

struct ImageEntry {
  std::string path;   // file to read
  std::string name;   // '/'-separated name used in outputs (see EnumerateImages)
  std::string error;  // non-empty: this entry cannot be processed (e.g. listed but missing)
};

struct ImageEnumerationOptions {
  // Names are paths relative to `root` (and list-file lines are resolved against it). Empty:
  // list lines are relative to the current directory, a directory's images are named relative
  // to that directory, and an image file given directly is named by its file name.
  std::string root;

  bool Check(std::string* error) const;
};

// Expands `inputs` in order: a directory gives its images (recursive, extension filter,
// sorted by '/'-separated relative path, byte order, symlinked directories not followed); a
// file with a list extension gives its lines ('#' starts a comment, blank lines and
// surrounding whitespace ignored, CRLF accepted); any other path is one image. A missing
// input, one that is not a regular file (a FIFO, a device), a missing listed file, an
// unreadable list, a name that cannot be used in the outputs (backslash, control character) or
// a second image with the same name gives an entry with `error` set. Names of files outside
// `root` fall back to the no-root rule.
// Throws InvalidArgument when options.Check fails or `root` is not a directory, and when a
// list line is an absolute path or leaves the root with '..' (its name would point outside
// every output folder): "<list>:<line>: '<entry>' is an absolute path; ...". Nothing is read
// or written before that, so a bad list stops the run before any work.
std::vector<ImageEntry> EnumerateImages(const std::vector<std::string>& inputs,
                                        const ImageEnumerationOptions& options = {});

// The largest image file read (bytes): what cv::imdecode takes (an int-sized buffer).
constexpr long long kMaxImageFileBytes = 2147483647LL;
// The default pixel limit: OpenCV's own (CV_IO_MAX_IMAGE_PIXELS), checked here against the
// size the file's header declares, before decoding.
constexpr long long kDefaultMaxImagePixels = 1LL << 30;
// List files larger than this are refused (bytes).
constexpr long long kMaxListFileBytes = 256LL << 20;

struct ImageLoadOptions {
  // Files larger than this are refused before they are read; in [1, kMaxImageFileBytes].
  long long max_file_bytes = kMaxImageFileBytes;
  // Images whose header declares more pixels (width x height) are refused before decoding
  // (PNG IHDR, JPEG SOFn, PNM, BMP, TIFF, WebP headers), and any image with more pixels after
  // decoding; >= 1.
  long long max_pixels = kDefaultMaxImagePixels;
  // How the pixel limit is named in messages ("the --max-pixels limit of 1000 pixels");
  // empty: "the limit of <max_pixels> pixels".
  std::string max_pixels_name;
  // JPEG only: decode corrupt entropy-coded data as libjpeg does after a warning (damaged
  // blocks come out grey) instead of refusing the file.
  bool accept_corrupt = false;
  // For callers that only use grey (the detectors and descriptors convert colour to grey
  // themselves): colour JPEGs are decoded to their luminance channel, which skips libjpeg's
  // chroma transforms, upsampling and colour conversion (about half the decoding time). The
  // result is 8-bit grey; it equals cv::cvtColor(BGR2GRAY) of the colour decode up to rounding
  // (a few levels on a few pixels in a thousand, where the colour decode clamps saturated colours).
  // Other formats decode as without it.
  bool luminance_only = false;

  bool Check(std::string* error) const;
};

// Reads and decodes one image: 8-bit or 16-bit, grey or BGR (alpha dropped, EXIF orientation
// applied, as cv::imread with IMREAD_ANYDEPTH | IMREAD_ANYCOLOR; JPEGs are decoded by libjpeg
// directly, with the same settings and so the same pixels, but every libjpeg warning about
// corrupt data is an error). Only regular files are read (a FIFO would block, /dev/zero never
// ends). Throws IoError "<path>: <reason>" where reason is one of: no such file, is a directory,
// not a regular file (a FIFO | a character device | ...), cannot read (<errno text>), file is
// N bytes, more than the limit, empty file (0 bytes), truncated <format> (<detail>), image is
// 0 x 0, the <format> header declares W x H (N pixels), more than <limit>, not a recognised
// image format, corrupt JPEG data (<libjpeg's message>), or corrupt <format> data.
// Throws InvalidArgument when options.Check fails.
cv::Mat LoadImage(const std::string& path, const ImageLoadOptions& options = {});

}  // namespace ness
