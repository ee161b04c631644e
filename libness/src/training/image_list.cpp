// SPDX-License-Identifier: MIT
// Image lists: data_lists/ text files and folder scans (see image_list.hpp).
#include "libness/src/training/image_list.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>

#include "ness/error.hpp"
#include "ness/image_input.hpp"

namespace ness::training {
namespace fs = std::filesystem;

namespace {

std::string Trim(const std::string& s) {
  size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  size_t e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> ScanFolder(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_regular_file(ec) && HasImageExtension(it->path().string())) {
      out.push_back(it->path().string());
    }
  }
  if (ec) throw IoError("image folder '" + dir.string() + "': " + ec.message());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

std::vector<std::string> LoadImageList(const std::string& list, const std::string& root) {
  std::error_code ec;
  if (fs::is_directory(list, ec)) {
    auto images = ScanFolder(list);
    if (images.empty()) throw IoError("image folder '" + list + "' holds no image files");
    return images;
  }
  std::ifstream in(list);
  if (!in) throw IoError("cannot open image list '" + list + "'");
  const fs::path base = root.empty() ? fs::path(list).parent_path() : fs::path(root);
  std::vector<std::string> images;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    line = Trim(line);
    if (line.empty() || line[0] == '#') continue;
    fs::path p(line);
    if (p.is_relative()) p = base / p;
    if (!fs::is_regular_file(p, ec)) {
      throw IoError("image list '" + list + "' line " + std::to_string(number) + ": '" +
                    p.string() + "' is not a file");
    }
    images.push_back(p.string());
  }
  if (in.bad()) throw IoError("error reading image list '" + list + "'");
  if (images.empty()) throw IoError("image list '" + list + "' lists no images");
  return images;
}

}  // namespace ness::training
