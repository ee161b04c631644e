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
// input, a missing listed file, an unreadable list or a second image with the same name gives
// an entry with `error` set. Names of files outside `root` fall back to the no-root rule.
// Throws InvalidArgument when options.Check fails or `root` is not a directory.
std::vector<ImageEntry> EnumerateImages(const std::vector<std::string>& inputs,
                                        const ImageEnumerationOptions& options = {});

// Reads and decodes one image: 8-bit or 16-bit, grey or BGR (alpha dropped, EXIF orientation
// applied, as cv::imread with IMREAD_ANYDEPTH | IMREAD_ANYCOLOR). Throws IoError
// "<path>: <reason>" where reason is one of: no such file, is a directory, cannot read
// (<errno text>), empty file (0 bytes), truncated <format> (<detail>), image is 0 x 0,
// not a recognised image format, or corrupt <format> data.
cv::Mat LoadImage(const std::string& path);

}  // namespace ness
