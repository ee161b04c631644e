// SPDX-License-Identifier: MIT
// Input enumeration (directories, list files, names, order) and LoadImage's per-file reasons
// for missing, empty, truncated, 0 x 0, not-an-image and directory inputs.
#include "ness/image_input.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "ness/error.hpp"

#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

void WriteBytes(const fs::path& path, const std::string& bytes) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

cv::Mat RandomImage(int rows, int cols, int type) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(ness::test::TestSeed());
  rng.fill(m, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(type) == CV_16U ? 65535 : 255);
  return m;
}

// The IoError message of LoadImage(path), or "" when it loads.
std::string LoadError(const fs::path& path) {
  try {
    LoadImage(path.string());
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}

TEST(ImageInputTest, ExtensionsAreCaseInsensitive) {
  for (const char* p : {"a.jpg",
                        "a.JPG",
                        "b/c.JpEg",
                        "x.png",
                        "x.ppm",
                        "x.pgm",
                        "x.bmp",
                        "x.tif",
                        "x.TIFF",
                        "x.webp"}) {
    EXPECT_TRUE(HasImageExtension(p)) << p;
  }
  for (const char* p : {"a.txt", "a", "a.jpg.bak", "a.gif", "jpg"}) {
    EXPECT_FALSE(HasImageExtension(p)) << p;
  }
  EXPECT_TRUE(HasListExtension("pairs.TXT"));
  EXPECT_FALSE(HasListExtension("a.png"));
}

TEST(ImageInputTest, DirectoryIsRecursiveSortedAndFiltered) {
  const fs::path dir = test::ScratchDir();
  for (const char* f :
       {"b.png", "a.JPG", "sub/z.jpg", "sub/deeper/c.webp", "notes.txt", "sub/x.gif", "A.png"}) {
    WriteBytes(dir / f, "x");
  }
  const auto entries = EnumerateImages({dir.string()});
  std::vector<std::string> names;
  for (const auto& e : entries) {
    names.push_back(e.name);
    EXPECT_EQ(e.error, "");
    EXPECT_TRUE(fs::exists(e.path)) << e.path;
  }
  EXPECT_EQ(
      names,
      (std::vector<std::string>{"A.png", "a.JPG", "b.png", "sub/deeper/c.webp", "sub/z.jpg"}));
}

TEST(ImageInputTest, NamesAreRelativeToRootWhenGiven) {
  const fs::path root = test::ScratchDir();
  WriteBytes(root / "seq/1.png", "x");
  WriteBytes(root / "seq/2.png", "x");
  WriteBytes(root / "single.jpg", "x");
  ImageEnumerationOptions options;
  options.root = root.string();
  const auto entries =
      EnumerateImages({(root / "seq").string(), (root / "single.jpg").string()}, options);
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_EQ(entries[0].name, "seq/1.png");
  EXPECT_EQ(entries[1].name, "seq/2.png");
  EXPECT_EQ(entries[2].name, "single.jpg");
  // Without a root: relative to the directory given, file name for a file.
  const auto plain = EnumerateImages({(root / "seq").string(), (root / "single.jpg").string()});
  EXPECT_EQ(plain[0].name, "1.png");
  EXPECT_EQ(plain[2].name, "single.jpg");
}

TEST(ImageInputTest, ListFileWithCommentsBlanksCrlfAndMissingEntries) {
  const fs::path root = test::ScratchDir();
  WriteBytes(root / "i/a.png", "x");
  WriteBytes(root / "i/b.png", "x");
  WriteBytes(root / "list.txt",
             "# a comment\n\n  i/b.png  \r\ni/a.png # trailing comment\nmissing/c.png\n\t\ni\n");
  ImageEnumerationOptions options;
  options.root = root.string();
  const auto entries = EnumerateImages({(root / "list.txt").string()}, options);
  ASSERT_EQ(entries.size(), 4u);
  EXPECT_EQ(entries[0].name, "i/b.png");  // list order is kept
  EXPECT_EQ(entries[0].error, "");
  EXPECT_EQ(entries[1].name, "i/a.png");
  EXPECT_EQ(entries[2].name, "missing/c.png");
  EXPECT_THAT(entries[2].error, HasSubstr("list.txt:5 but missing"));
  EXPECT_THAT(entries[3].error, HasSubstr("is a directory"));
}

TEST(ImageInputTest, MissingInputAndDuplicateNamesAreEntryErrors) {
  const fs::path dir = test::ScratchDir();
  WriteBytes(dir / "one/a.png", "x");
  WriteBytes(dir / "two/a.png", "x");
  const auto entries = EnumerateImages(
      {(dir / "nope.jpg").string(), (dir / "one").string(), (dir / "two").string()});
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_THAT(entries[0].error, HasSubstr("no such file"));
  EXPECT_EQ(entries[1].error, "");
  EXPECT_THAT(entries[2].error, HasSubstr("duplicate image name 'a.png'"));
}

TEST(ImageInputTest, RootMustBeADirectory) {
  ImageEnumerationOptions options;
  options.root = (test::ScratchDir() / "absent").string();
  std::string error;
  EXPECT_FALSE(options.Check(&error));
  EXPECT_THAT(error, HasSubstr("root"));
  EXPECT_THROW(EnumerateImages({"x.png"}, options), InvalidArgument);
}

TEST(ImageInputTest, LoadsGoodImagesKeepingDepthAndChannels) {
  const fs::path dir = test::ScratchDir();
  const cv::Mat bgr = RandomImage(7, 9, CV_8UC3);
  const cv::Mat grey16 = RandomImage(5, 3, CV_16UC1);
  const cv::Mat grey = RandomImage(1, 1, CV_8UC1);
  ASSERT_TRUE(cv::imwrite((dir / "c.png").string(), bgr));
  ASSERT_TRUE(cv::imwrite((dir / "g16.png").string(), grey16));
  ASSERT_TRUE(cv::imwrite((dir / "g.pgm").string(), grey));
  const cv::Mat a = LoadImage((dir / "c.png").string());
  const cv::Mat b = LoadImage((dir / "g16.png").string());
  const cv::Mat c = LoadImage((dir / "g.pgm").string());
  EXPECT_EQ(a.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(a, bgr, cv::NORM_INF), 0);
  EXPECT_EQ(b.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(b, grey16, cv::NORM_INF), 0);
  EXPECT_EQ(c.type(), CV_8UC1);
  EXPECT_EQ(c.at<uint8_t>(0, 0), grey.at<uint8_t>(0, 0));
  // A bundled photo decodes (and passes the JPEG end-of-image check).
  const cv::Mat building = LoadImage(test::SourceDir() + "/data/images/building.jpg");
  EXPECT_EQ(building.cols, 868);
  EXPECT_EQ(building.rows, 600);
}

TEST(ImageInputTest, BadFilesGiveOneClearReasonEach) {
  const fs::path dir = test::ScratchDir();
  const std::string jpg = ReadBytes(test::SourceDir() + "/data/images/building.jpg");
  ASSERT_GT(jpg.size(), 1000u);
  std::vector<uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", RandomImage(32, 32, CV_8UC3), png));
  const std::string png_bytes(png.begin(), png.end());
  std::string png_zero_width = png_bytes;
  for (int i = 16; i < 20; ++i) png_zero_width[i] = 0;  // IHDR width = 0

  WriteBytes(dir / "empty.jpg", "");
  WriteBytes(dir / "truncated.jpg", jpg.substr(0, jpg.size() / 2));
  WriteBytes(dir / "header_only.jpg", jpg.substr(0, 200));
  WriteBytes(dir / "truncated.png", png_bytes.substr(0, png_bytes.size() - 40));
  WriteBytes(dir / "text.jpg", "this is not an image, just text\n");
  WriteBytes(dir / "zero.pgm", "P5\n0 0\n255\n");
  WriteBytes(dir / "zero.png", png_zero_width);
  fs::create_directories(dir / "folder.png");

  EXPECT_THAT(LoadError(dir / "missing.png"), HasSubstr("missing.png: no such file"));
  EXPECT_THAT(LoadError(dir / "empty.jpg"), HasSubstr("empty.jpg: empty file (0 bytes)"));
  EXPECT_THAT(LoadError(dir / "truncated.jpg"), HasSubstr("truncated.jpg: truncated JPEG"));
  EXPECT_THAT(LoadError(dir / "header_only.jpg"), HasSubstr("header_only.jpg: truncated JPEG"));
  EXPECT_THAT(LoadError(dir / "truncated.png"), HasSubstr("truncated.png: truncated PNG"));
  EXPECT_THAT(LoadError(dir / "text.jpg"), HasSubstr("text.jpg: not a recognised image format"));
  EXPECT_THAT(LoadError(dir / "zero.pgm"), HasSubstr("zero.pgm: image is 0 x 0"));
  EXPECT_THAT(LoadError(dir / "zero.png"), HasSubstr("zero.png: image is 0 x 0"));
  EXPECT_THAT(LoadError(dir / "folder.png"), HasSubstr("folder.png: is a directory"));
}

}  // namespace
}  // namespace ness
