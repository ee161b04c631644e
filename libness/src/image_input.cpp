// SPDX-License-Identifier: MIT
// Input enumeration (files, directories, list files) and image loading with per-file reasons:
// regular files only, bounded reads, the declared size checked before decoding, JPEG through
// the strict libjpeg decoder.
#include "ness/image_input.hpp"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>
#include <system_error>

#include "ness/error.hpp"

#include "base/util/check_options.hpp"
#include "libness/src/io/bounded_read.hpp"
#include "libness/src/io/feature_arrays.hpp"
#include "libness/src/io/image_header.hpp"
#include "libness/src/io/jpeg_decoder.hpp"

namespace ness {

namespace {

namespace fs = std::filesystem;

std::string LowerExtension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  return ext;
}

// `path` relative to `base` when it lies inside it, else "".
std::string RelativeInside(const fs::path& path, const fs::path& base) {
  std::error_code ec;
  const fs::path a = fs::absolute(path, ec).lexically_normal();
  const fs::path b = fs::absolute(base, ec).lexically_normal();
  const fs::path rel = a.lexically_relative(b);
  if (rel.empty() || rel == "." || *rel.begin() == "..") return "";
  return rel.generic_string();
}

std::string Trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return "";
  const auto last = s.find_last_not_of(" \t\r\n");
  return s.substr(first, last - first + 1);
}

class Enumerator {
 public:
  explicit Enumerator(const ImageEnumerationOptions& options) : root_(options.root) {}

  void AddInput(const std::string& input) {
    std::error_code ec;
    const fs::file_status st = fs::status(input, ec);
    if (!fs::exists(st)) {
      Add(input, NameFor(input, fs::path(input).parent_path(), false), "no such file or directory");
    } else if (fs::is_directory(st)) {
      AddDirectory(input);
    } else if (!fs::is_regular_file(st)) {
      Add(input,
          NameFor(input, fs::path(input).parent_path(), false),
          io::NotRegularFileReason(input));
    } else if (HasListExtension(input)) {
      AddList(input);
    } else {
      Add(input, NameFor(input, fs::path(input).parent_path(), false), "");
    }
  }

  std::vector<ImageEntry> Take() { return std::move(entries_); }

 private:
  // Name of `path`: relative to root when inside it; else relative to `base` (directory
  // inputs) or the file name (files given directly).
  std::string NameFor(const std::string& path, const fs::path& base, bool under_base) const {
    if (!root_.empty()) {
      const std::string rel = RelativeInside(path, root_);
      if (!rel.empty()) return rel;
    }
    if (under_base) {
      const std::string rel = RelativeInside(path, base);
      if (!rel.empty()) return rel;
    }
    return fs::path(path).filename().generic_string();
  }

  void Add(const std::string& path, const std::string& name, std::string error) {
    if (error.empty()) {
      try {
        io::CheckImageName(name);
      } catch (const InvalidArgument& e) {
        error = e.what();
      }
    }
    if (error.empty() && !seen_.insert(name).second) {
      error = "duplicate image name '" + name + "' (already given by an earlier input)";
    }
    entries_.push_back({path, name, std::move(error)});
  }

  void AddDirectory(const std::string& dir) {
    std::vector<std::pair<std::string, std::string>> found;  // (name, path)
    std::error_code ec;
    fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec),
        end;
    if (ec) {
      Add(dir, fs::path(dir).filename().generic_string(), "cannot list directory: " + ec.message());
      return;
    }
    for (; it != end; it.increment(ec)) {
      if (ec) break;
      std::error_code fec;
      if (!it->is_regular_file(fec) || !HasImageExtension(it->path().string())) continue;
      const std::string path = it->path().string();
      found.emplace_back(NameFor(path, dir, true), path);
    }
    if (ec)
      Add(dir, fs::path(dir).filename().generic_string(), "error while listing: " + ec.message());
    std::sort(found.begin(), found.end());
    for (const auto& [name, path] : found) Add(path, name, "");
  }

  void AddList(const std::string& list) {
    std::vector<uint8_t> bytes;
    try {
      bytes = io::ReadRegularFile(list, kMaxListFileBytes, "the list-file limit");
    } catch (const IoError& e) {
      const std::string what = e.what();
      // The message starts with "<list>: "; keep the reason only.
      Add(list,
          fs::path(list).filename().generic_string(),
          "cannot read list file: " + what.substr(std::min(what.size(), list.size() + 2)));
      return;
    }
    std::istringstream in(std::string(bytes.begin(), bytes.end()));
    std::string line;
    int line_number = 0;
    while (std::getline(in, line)) {
      ++line_number;
      const auto hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      const std::string entry = Trim(line);
      if (entry.empty()) continue;
      const std::string where = list + ":" + std::to_string(line_number);
      // The entry is also the image's name in every output: it must stay inside the root
      // (and so inside every output folder), whatever --root is.
      const fs::path normal = fs::path(entry).lexically_normal();
      if (fs::path(entry).is_absolute()) {
        throw InvalidArgument(where + ": '" + entry +
                              "' is an absolute path; list entries are paths relative to --root "
                              "(or to the current directory without it), and name the outputs");
      }
      if (!normal.empty() && *normal.begin() == "..") {
        throw InvalidArgument(where + ": '" + entry +
                              "' leaves the root with '..'; list entries are paths inside "
                              "--root (or the current directory), and name the outputs");
      }
      const fs::path path = root_.empty() ? fs::path(entry) : fs::path(root_) / entry;
      const std::string name = normal.generic_string();
      std::error_code ec;
      const fs::file_status st = fs::status(path, ec);
      std::string error;
      if (!fs::exists(st)) {
        error = "listed in " + where + " but missing";
      } else if (fs::is_directory(st)) {
        error = "listed in " + where + " but is a directory";
      } else if (!fs::is_regular_file(st)) {
        error = "listed in " + where + " but " + io::NotRegularFileReason(path.string());
      }
      Add(path.string(), name, error);
    }
  }

  std::string root_;
  std::vector<ImageEntry> entries_;
  std::set<std::string> seen_;
};

bool EndsWith(const std::vector<uint8_t>& b, std::initializer_list<uint8_t> tail) {
  if (b.size() < tail.size()) return false;
  return std::equal(tail.begin(), tail.end(), b.end() - static_cast<long>(tail.size()));
}

uint32_t Be32(const std::vector<uint8_t>& b, size_t at) {
  return (uint32_t(b[at]) << 24) | (uint32_t(b[at + 1]) << 16) | (uint32_t(b[at + 2]) << 8) |
         uint32_t(b[at + 3]);
}

// Format-specific checks that decoders do not make (libjpeg decodes a truncated file into a
// grey-padded image with only a warning). Returns "" or the reason.
std::string CheckContainer(const std::vector<uint8_t>& b) {
  if (b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) {
    // The last start-of-scan marker (FF DA) must be followed by end-of-image (FF D9). In
    // entropy-coded data FF is always stuffed (FF 00), so neither occurs there by accident.
    // The next i >= from with b[i] == FF and a byte after it (memchr: a tenth of a byte loop's
    // time on a 1 MB photo), or npos.
    auto next_ff = [&b](size_t from) {
      if (from + 1 >= b.size()) return std::string::npos;
      const void* hit = std::memchr(b.data() + from, 0xFF, b.size() - 1 - from);
      return hit == nullptr ? std::string::npos
                            : static_cast<size_t>(static_cast<const uint8_t*>(hit) - b.data());
    };
    size_t sos = std::string::npos;
    for (size_t i = next_ff(0); i != std::string::npos; i = next_ff(i + 1)) {
      if (b[i + 1] == 0xDA) sos = i;
    }
    if (sos == std::string::npos) return "truncated JPEG (no image data)";
    for (size_t i = next_ff(sos + 2); i != std::string::npos; i = next_ff(i + 1)) {
      if (b[i + 1] == 0xD9) return "";
    }
    return "truncated JPEG (no end-of-image marker)";
  }
  static const uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (b.size() >= 8 && std::equal(kPng, kPng + 8, b.begin())) {
    if (b.size() >= 24 && (Be32(b, 16) == 0 || Be32(b, 20) == 0)) return "image is 0 x 0";
    if (!EndsWith(b, {'I', 'E', 'N', 'D', 0xAE, 0x42, 0x60, 0x82})) {
      return "truncated PNG (no IEND chunk)";
    }
    return "";
  }
  if (b.size() >= 2 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6') {
    const io::ImageHeader h = io::ReadImageHeader(b);  // PNM: magic, width, height
    if (h.has_size && (h.width == 0 || h.height == 0)) return "image is 0 x 0";
  }
  return "";
}

}  // namespace

bool HasImageExtension(const std::string& path) {
  static const std::set<std::string> kExt = {
      ".jpg", ".jpeg", ".png", ".ppm", ".pgm", ".pbm", ".pnm", ".bmp", ".tif", ".tiff", ".webp"};
  return kExt.count(LowerExtension(path)) > 0;
}

bool HasListExtension(const std::string& path) {
  const std::string ext = LowerExtension(path);
  return ext == ".txt" || ext == ".lst" || ext == ".list";
}

bool ImageEnumerationOptions::Check(std::string* error) const {
  std::error_code ec;
  if (!root.empty() && !fs::is_directory(root, ec)) {
    if (error) {
      *error = "Invalid ImageEnumerationOptions::root = '" + root +
               "'. Violated constraint: root is an existing directory";
    }
    return false;
  }
  return true;
}

std::vector<ImageEntry> EnumerateImages(const std::vector<std::string>& inputs,
                                        const ImageEnumerationOptions& options) {
  util::ThrowIfInvalid(options);
  Enumerator e(options);
  for (const auto& input : inputs) e.AddInput(input);
  return e.Take();
}

bool ImageLoadOptions::Check(std::string* error) const {
  auto fail = [&](const std::string& what, long long value, const std::string& rule) {
    if (error) {
      *error = "Invalid ImageLoadOptions::" + what + " = " + std::to_string(value) +
               ". Violated constraint: " + rule;
    }
    return false;
  };
  if (max_file_bytes < 1 || max_file_bytes > kMaxImageFileBytes)
    return fail("max_file_bytes", max_file_bytes, "max_file_bytes in [1, 2147483647]");
  if (max_pixels < 1) return fail("max_pixels", max_pixels, "max_pixels >= 1");
  return true;
}

cv::Mat LoadImage(const std::string& path, const ImageLoadOptions& options) {
  util::ThrowIfInvalid(options);
  const std::vector<uint8_t> bytes =
      io::ReadRegularFile(path, static_cast<uint64_t>(options.max_file_bytes), "");
  if (bytes.empty()) throw IoError(path + ": empty file (0 bytes)");
  const io::ImageHeader header = io::ReadImageHeader(bytes);
  const std::string limit = options.max_pixels_name.empty()
                                ? "the limit of " + std::to_string(options.max_pixels) + " pixels"
                                : options.max_pixels_name;
  auto check_pixels = [&](int64_t width, int64_t height, const std::string& source) {
    const double pixels = static_cast<double>(width) * static_cast<double>(height);
    if (pixels > static_cast<double>(options.max_pixels)) {
      // A header can declare more than 2^63 pixels (two 32-bit sizes): exact in 64 unsigned
      // bits when both sizes are below 2^32, otherwise printed from the double.
      char count[32];
      if (width >= 0 && height >= 0 && width < (int64_t{1} << 32) && height < (int64_t{1} << 32)) {
        std::snprintf(
            count,
            sizeof count,
            "%llu",
            static_cast<unsigned long long>(width) * static_cast<unsigned long long>(height));
      } else {
        std::snprintf(count, sizeof count, "%.0f", pixels);
      }
      throw IoError(path + ": " + source + " " + std::to_string(width) + " x " +
                    std::to_string(height) + " (" + count + " pixels), more than " + limit);
    }
  };
  if (header.has_size) {
    if (header.width == 0 || header.height == 0) throw IoError(path + ": image is 0 x 0");
    check_pixels(header.width, header.height, "the " + header.format + " header declares");
  }
  // Only the formats ness lists (kImageExtensions) reach a decoder: OpenCV would try every
  // codec it was built with, DICOM's libgdcm among them, which aborts the process on an
  // assertion for some damaged files (docs/reliability.md, section Fuzzing).
  if (header.format == "image")
    throw IoError(path +
                  ": not a recognised image format (ness reads JPEG, PNG, PNM, BMP, TIFF "
                  "and WebP)");
  const std::string container = CheckContainer(bytes);
  if (!container.empty()) throw IoError(path + ": " + container);
  cv::Mat image;
  if (header.format == "JPEG") {
    io::JpegDecodeResult jpeg =
        io::DecodeJpeg(bytes, !options.accept_corrupt, options.max_pixels, options.luminance_only);
    if (jpeg.too_large) {
      check_pixels(jpeg.frame_width, jpeg.frame_height, "the JPEG frame header declares");
    }
    image = jpeg.image;
    if (image.empty()) {
      throw IoError(path + ": corrupt JPEG data (" + jpeg.error +
                    (options.accept_corrupt ? ")" : "); --accept-corrupt decodes it anyway"));
    }
  } else {
    try {
      image = cv::imdecode(bytes, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
    } catch (const cv::Exception& e) {
      throw IoError(path + ": corrupt " + header.format + " data (" + e.err + ")");
    }
  }
  if (image.empty()) {
    throw IoError(path + ": corrupt or truncated " + header.format + " data (decoder failed)");
  }
  if (image.cols == 0 || image.rows == 0) throw IoError(path + ": image is 0 x 0");
  check_pixels(image.cols, image.rows, "the decoded image is");
  return image;
}

}  // namespace ness
