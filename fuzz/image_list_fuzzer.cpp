// SPDX-License-Identifier: MIT
// Fuzzes the image list files of `ness extract` (one path a line, comments, CRLF, names resolved
// against --root and checked), with and without a root. The scratch folder holds a few images
// (a.png, d/b.jpg) for lines to name.
#include <cstdint>

#include "ness/image_input.hpp"

#include "fuzz/fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string dir = ness::fuzz::ScratchDir();
  static const bool made = [&] {
    static const uint8_t kByte = 0;
    ness::fuzz::WriteScratch("a.png", &kByte, 1);
    std::filesystem::create_directories(dir + "/d");
    ness::fuzz::WriteScratch("d/b.jpg", &kByte, 1);
    return true;
  }();
  (void)made;
  const std::string list = ness::fuzz::WriteScratch("list.txt", data, size);
  ness::ImageEnumerationOptions with_root;
  with_root.root = dir;
  ness::fuzz::Parses([&] { (void)ness::EnumerateImages({list}, with_root); });
  ness::fuzz::Parses([&] { (void)ness::EnumerateImages({list, dir + "/d"}); });
  return 0;
}
