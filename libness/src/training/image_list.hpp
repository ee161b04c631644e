// SPDX-License-Identifier: MIT
// Image lists for training and validation: a data_lists/ text file (one image path per line,
// relative to a dataset root; blank lines and lines starting with '#' are ignored) or a folder
// (every file below it with an image extension of ness::HasImageExtension, ness/image_input.hpp,
// sorted by path).
#pragma once

#include <string>
#include <vector>

namespace ness::training {

// `list`: a text file or a folder. `root`: prefix for relative paths in a text file; empty means
// the text file's own folder. Returns absolute or root-joined paths in list order (folders:
// sorted). Throws IoError naming the list (and the line) when the list cannot be read, a listed
// file does not exist, or the list is empty. Files are not decoded here.
std::vector<std::string> LoadImageList(const std::string& list, const std::string& root = "");

}  // namespace ness::training
