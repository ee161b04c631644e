// SPDX-License-Identifier: MIT
// Input enumeration (directories, list files, names, order) and LoadImage's per-file reasons
// for missing, empty, truncated, 0 x 0, not-an-image and directory inputs; inputs that are not
// regular files, size and pixel limits read from the headers, corrupt JPEG data, and the strict
// JPEG decoder agreeing with OpenCV's bit for bit.
#include "ness/image_input.hpp"

#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "ness/error.hpp"

#include "libness/src/io/jpeg_decoder.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

cv::Mat RandomImage(int rows, int cols, int type) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(ness::test::TestSeed());
  rng.fill(m, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(type) == CV_16U ? 65535 : 255);
  return m;
}

// The IoError message of LoadImage(path), or "" when it loads.
std::string LoadError(const fs::path& path, const ImageLoadOptions& options = {}) {
  try {
    LoadImage(path.string(), options);
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}

std::string EncodeJpeg(const cv::Mat& image, std::vector<int> params = {}) {
  std::vector<uint8_t> bytes;
  EXPECT_TRUE(cv::imencode(".jpg", image, bytes, params));
  return std::string(bytes.begin(), bytes.end());
}

// A smooth colour image (JPEG-friendly, so that every coefficient path is exercised).
cv::Mat Gradient(int rows, int cols) {
  cv::Mat m(rows, cols, CV_8UC3);
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x)
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(x * 255 / cols),
                                        static_cast<uint8_t>(y * 255 / rows),
                                        static_cast<uint8_t>((x * y) % 251));
  return m;
}

// `jpeg` with an Exif APP1 segment holding only the orientation tag, right after SOI.
std::string WithExifOrientation(const std::string& jpeg, int orientation) {
  std::string tiff = "MM";
  tiff += std::string("\x00\x2a\x00\x00\x00\x08", 6);          // magic 42, IFD0 at 8
  tiff += std::string("\x00\x01", 2);                          // one entry
  tiff += std::string("\x01\x12\x00\x03\x00\x00\x00\x01", 8);  // 0x0112 SHORT x 1
  tiff += static_cast<char>(0);
  tiff += static_cast<char>(orientation);
  tiff += std::string("\x00\x00\x00\x00\x00\x00", 6);  // value padding, next IFD 0
  const std::string payload = std::string("Exif\0\0", 6) + tiff;
  const size_t length = payload.size() + 2;
  std::string app1 = "\xFF\xE1";
  app1 += static_cast<char>(length >> 8);
  app1 += static_cast<char>(length & 0xFF);
  return jpeg.substr(0, 2) + app1 + payload + jpeg.substr(2);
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
    test::WriteFile(dir / f, "x");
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
  test::WriteFile(root / "seq/1.png", "x");
  test::WriteFile(root / "seq/2.png", "x");
  test::WriteFile(root / "single.jpg", "x");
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
  test::WriteFile(root / "i/a.png", "x");
  test::WriteFile(root / "i/b.png", "x");
  test::WriteFile(
      root / "list.txt",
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
  test::WriteFile(dir / "one/a.png", "x");
  test::WriteFile(dir / "two/a.png", "x");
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
  const std::string jpg = test::ReadFile(test::SourceDir() + "/data/images/building.jpg");
  ASSERT_GT(jpg.size(), 1000u);
  std::vector<uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", RandomImage(32, 32, CV_8UC3), png));
  const std::string png_bytes(png.begin(), png.end());
  std::string png_zero_width = png_bytes;
  for (int i = 16; i < 20; ++i) png_zero_width[i] = 0;  // IHDR width = 0

  test::WriteFile(dir / "empty.jpg", "");
  test::WriteFile(dir / "truncated.jpg", jpg.substr(0, jpg.size() / 2));
  test::WriteFile(dir / "header_only.jpg", jpg.substr(0, 200));
  test::WriteFile(dir / "truncated.png", png_bytes.substr(0, png_bytes.size() - 40));
  test::WriteFile(dir / "text.jpg", "this is not an image, just text\n");
  test::WriteFile(dir / "zero.pgm", "P5\n0 0\n255\n");
  test::WriteFile(dir / "zero.png", png_zero_width);
  fs::create_directories(dir / "folder.png");

  EXPECT_THAT(LoadError(dir / "missing.png"), HasSubstr("missing.png: no such file"));
  EXPECT_THAT(LoadError(dir / "empty.jpg"), HasSubstr("empty.jpg: empty file (0 bytes)"));
  EXPECT_THAT(LoadError(dir / "truncated.jpg"),
              HasSubstr("truncated.jpg: truncated JPEG (no end-of-image marker)"));
  EXPECT_THAT(LoadError(dir / "header_only.jpg"),
              HasSubstr("header_only.jpg: truncated JPEG (no image data)"));
  // The marker scan at the ends of the data: an FF as the last byte, with and without the
  // end-of-image marker before it.
  ASSERT_EQ(jpg.substr(jpg.size() - 2), std::string("\xFF\xD9"));
  test::WriteFile(dir / "trailing_ff.jpg", jpg + "\xFF");
  test::WriteFile(dir / "no_eoi_ff.jpg", jpg.substr(0, jpg.size() - 2) + "\xFF");
  EXPECT_EQ(LoadImage((dir / "trailing_ff.jpg").string()).size(),
            cv::imread(test::SourceDir() + "/data/images/building.jpg").size());
  EXPECT_THAT(LoadError(dir / "no_eoi_ff.jpg"),
              HasSubstr("no_eoi_ff.jpg: truncated JPEG (no end-of-image marker)"));
  EXPECT_THAT(LoadError(dir / "truncated.png"), HasSubstr("truncated.png: truncated PNG"));
  EXPECT_THAT(LoadError(dir / "text.jpg"), HasSubstr("text.jpg: not a recognised image format"));
  EXPECT_THAT(LoadError(dir / "zero.pgm"), HasSubstr("zero.pgm: image is 0 x 0"));
  EXPECT_THAT(LoadError(dir / "zero.png"), HasSubstr("zero.png: image is 0 x 0"));
  EXPECT_THAT(LoadError(dir / "folder.png"), HasSubstr("folder.png: is a directory"));
}

TEST(ImageInputTest, FifoIsRefusedWithoutBlocking) {
  const fs::path dir = test::ScratchDir();
  const fs::path fifo = dir / "fifo.png";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // Should LoadImage open the FIFO for reading, this writer unblocks it (and then closes it,
  // so that a reader sees an empty file) instead of the test hanging.
  std::atomic<bool> done{false};
  std::thread writer([&] {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    while (!done && std::chrono::steady_clock::now() < end) {
      const int fd = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK);
      if (fd >= 0) {
        ::close(fd);
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  const std::string error = LoadError(fifo);
  done = true;
  writer.join();
  EXPECT_THAT(error, HasSubstr("fifo.png: not a regular file (a FIFO)"));
  const auto entries = EnumerateImages({fifo.string()});
  ASSERT_EQ(entries.size(), 1u);
  EXPECT_THAT(entries[0].error, HasSubstr("not a regular file (a FIFO)"));
  EXPECT_THAT(LoadError("/dev/zero"),
              HasSubstr("/dev/zero: not a regular file (a character device)"));
  // A list file must be a regular file too (reading a FIFO list would block).
  ASSERT_EQ(::mkfifo((dir / "list.txt").c_str(), 0600), 0);
  const auto listed = EnumerateImages({(dir / "list.txt").string()});
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_THAT(listed[0].error, HasSubstr("not a regular file (a FIFO)"));
}

TEST(ImageInputTest, FileSizeLimit) {
  const fs::path dir = test::ScratchDir();
  ASSERT_TRUE(cv::imwrite((dir / "a.png").string(), RandomImage(32, 32, CV_8UC3)));
  const auto size = fs::file_size(dir / "a.png");
  ImageLoadOptions options;
  options.max_file_bytes = 100;
  EXPECT_THAT(LoadError(dir / "a.png", options),
              HasSubstr("a.png: file is " + std::to_string(size) +
                        " bytes, more than the limit of 100 bytes"));
  options.max_file_bytes = size;
  EXPECT_EQ(LoadError(dir / "a.png", options), "");
  std::string error;
  options.max_file_bytes = 0;
  EXPECT_FALSE(options.Check(&error));
}

TEST(ImageInputTest, DeclaredSizeIsCheckedBeforeDecoding) {
  const fs::path dir = test::ScratchDir();
  std::vector<uint8_t> png;
  ASSERT_TRUE(cv::imencode(".png", RandomImage(32, 32, CV_8UC3), png));
  std::string huge(png.begin(), png.end());
  for (int at : {16, 20}) {  // IHDR width and height: 60000 (0x0000EA60)
    huge[at] = 0;
    huge[at + 1] = 0;
    huge[at + 2] = static_cast<char>(0xEA);
    huge[at + 3] = 0x60;
  }
  test::WriteFile(dir / "huge.png", huge);
  EXPECT_THAT(LoadError(dir / "huge.png"),
              HasSubstr("huge.png: the PNG header declares 60000 x 60000 (3600000000 pixels), "
                        "more than the limit of 1073741824 pixels"));
  // JPEG: the frame header (SOF0) holds height, then width.
  std::string jpeg = EncodeJpeg(Gradient(16, 24));
  const size_t sof = jpeg.find("\xFF\xC0");
  ASSERT_NE(sof, std::string::npos);
  jpeg[sof + 5] = static_cast<char>(0xEA);  // height 60000
  jpeg[sof + 6] = 0x60;
  jpeg[sof + 7] = static_cast<char>(0xEA);  // width 60000
  jpeg[sof + 8] = 0x60;
  test::WriteFile(dir / "huge.jpg", jpeg);
  EXPECT_THAT(LoadError(dir / "huge.jpg"),
              HasSubstr("huge.jpg: the JPEG header declares 60000 x 60000 (3600000000 pixels)"));
  // A damaged segment before the frame header (an APP0 whose length field says 0): libjpeg
  // skips its length field and reads on to the frame header, so the size check does too.
  std::string hidden = jpeg;
  hidden.insert(2, std::string("\xFF\xE0\x00\x00", 4));
  test::WriteFile(dir / "hidden.jpg", hidden);
  EXPECT_THAT(LoadError(dir / "hidden.jpg"),
              HasSubstr("hidden.jpg: the JPEG header declares 60000 x 60000 (3600000000 pixels)"));
  // The caller's limit and its name.
  ASSERT_TRUE(cv::imwrite((dir / "small.pgm").string(), RandomImage(10, 20, CV_8UC1)));
  ImageLoadOptions options;
  options.max_pixels = 100;
  options.max_pixels_name = "the --max-pixels limit of 100";
  EXPECT_THAT(LoadError(dir / "small.pgm", options),
              HasSubstr("small.pgm: the PNM header declares 20 x 10 (200 pixels), more than the "
                        "--max-pixels limit of 100"));
  for (const char* ext : {".bmp", ".tif", ".webp"}) {
    const fs::path path = dir / (std::string("small") + ext);
    ASSERT_TRUE(cv::imwrite(path.string(), RandomImage(10, 20, CV_8UC3))) << ext;
    EXPECT_THAT(LoadError(path, options), HasSubstr("header declares 20 x 10 (200 pixels)")) << ext;
  }
}

TEST(ImageInputTest, JpegDecoderChecksTheFrameItReads) {
  // The decoder's own check, whatever a header scan found: nothing is decoded past the limit.
  const std::string jpeg = EncodeJpeg(Gradient(16, 24));
  const std::vector<uint8_t> bytes(jpeg.begin(), jpeg.end());
  const io::JpegDecodeResult over = io::DecodeJpeg(bytes, true, 24 * 16 - 1);
  EXPECT_TRUE(over.too_large);
  EXPECT_TRUE(over.image.empty());
  EXPECT_EQ(over.frame_width, 24);
  EXPECT_EQ(over.frame_height, 16);
  const io::JpegDecodeResult at = io::DecodeJpeg(bytes, true, 24 * 16);
  EXPECT_FALSE(at.too_large);
  EXPECT_EQ(at.image.cols, 24);
  EXPECT_EQ(at.image.rows, 16);
}

TEST(ImageInputTest, LuminanceOnlyDecodesColourJpegsToGrey) {
  const fs::path dir = test::ScratchDir();
  const std::string photo = test::SourceDir() + "/data/images/building.jpg";
  ImageLoadOptions grey;
  grey.luminance_only = true;
  const cv::Mat y = LoadImage(photo, grey);
  const cv::Mat colour = LoadImage(photo);
  ASSERT_EQ(colour.type(), CV_8UC3);
  ASSERT_EQ(y.type(), CV_8UC1);
  ASSERT_EQ(y.size(), colour.size());
  cv::Mat converted, diff;
  cv::cvtColor(colour, converted, cv::COLOR_BGR2GRAY);
  cv::absdiff(y, converted, diff);
  double max_diff = 0;
  cv::minMaxLoc(diff, nullptr, &max_diff);
  EXPECT_LE(max_diff, 8.0);  // saturated colours: the colour decode clamps R, G, B
  EXPECT_LT(cv::countNonZero(diff), static_cast<int>(diff.total() / 100)) << cv::countNonZero(diff);
  // EXIF orientation still applies; other formats are decoded as without the option.
  const std::string rotated = WithExifOrientation(EncodeJpeg(Gradient(16, 24)), 6);
  test::WriteFile(dir / "rotated.jpg", rotated);
  const cv::Mat r = LoadImage((dir / "rotated.jpg").string(), grey);
  EXPECT_EQ(r.type(), CV_8UC1);
  EXPECT_EQ(r.cols, 16);
  EXPECT_EQ(r.rows, 24);
  ASSERT_TRUE(cv::imwrite((dir / "colour.png").string(), RandomImage(10, 20, CV_8UC3)));
  EXPECT_EQ(LoadImage((dir / "colour.png").string(), grey).type(), CV_8UC3);
}

TEST(ImageInputTest, CorruptJpegDataIsAnError) {
  const fs::path dir = test::ScratchDir();
  const std::string jpg = test::ReadFile(test::SourceDir() + "/data/images/building.jpg");
  // Flipped bytes in the entropy-coded data (never into an FF, which would make a marker).
  std::string flipped = jpg;
  for (size_t i = jpg.size() / 3; i < jpg.size() / 3 + 64; ++i) {
    if (flipped[i] != '\xFF' && flipped[i] != 0x00) flipped[i] = static_cast<char>(~flipped[i]);
  }
  test::WriteFile(dir / "flipped.jpg", flipped);
  // A body cut short, with an end-of-image marker after it.
  test::WriteFile(dir / "cut.jpg", jpg.substr(0, jpg.size() / 2) + "\xFF\xD9");
  for (const char* name : {"flipped.jpg", "cut.jpg"}) {
    const std::string error = LoadError(dir / name);
    EXPECT_THAT(error, HasSubstr(std::string(name) + ": corrupt JPEG data (")) << error;
    EXPECT_THAT(error, HasSubstr("--accept-corrupt")) << error;
    ImageLoadOptions accept;
    accept.accept_corrupt = true;
    EXPECT_EQ(LoadError(dir / name, accept), "") << name;
  }
}

TEST(ImageInputTest, JpegDecodingMatchesOpenCv) {
  const fs::path dir = test::ScratchDir();
  cv::Mat grey;
  cv::cvtColor(Gradient(37, 53), grey, cv::COLOR_BGR2GRAY);
  std::vector<std::pair<std::string, std::string>> files = {
      {"building.jpg", test::ReadFile(test::SourceDir() + "/data/images/building.jpg")},
      {"grey.jpg", EncodeJpeg(grey)},
      {"progressive.jpg", EncodeJpeg(Gradient(45, 61), {cv::IMWRITE_JPEG_PROGRESSIVE, 1})},
      // Different luma and chroma qualities make OpenCV's encoder drop chroma subsampling.
      {"s444.jpg",
       EncodeJpeg(Gradient(33, 47),
                  {cv::IMWRITE_JPEG_LUMA_QUALITY, 90, cv::IMWRITE_JPEG_CHROMA_QUALITY, 70})},
      {"restart.jpg", EncodeJpeg(Gradient(40, 40), {cv::IMWRITE_JPEG_RST_INTERVAL, 2})}};
  const std::string base = EncodeJpeg(Gradient(31, 43));
  for (int orientation = 1; orientation <= 8; ++orientation) {
    files.emplace_back("exif" + std::to_string(orientation) + ".jpg",
                       WithExifOrientation(base, orientation));
  }
  for (const auto& [name, bytes] : files) {
    test::WriteFile(dir / name, bytes);
    const std::vector<uint8_t> buffer(bytes.begin(), bytes.end());
    const cv::Mat expected = cv::imdecode(buffer, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
    ASSERT_FALSE(expected.empty()) << name;
    const cv::Mat got = LoadImage((dir / name).string());
    ASSERT_EQ(got.type(), expected.type()) << name;
    ASSERT_EQ(got.size(), expected.size()) << name;
    EXPECT_EQ(cv::norm(got, expected, cv::NORM_INF), 0) << name;
  }
}

TEST(ImageInputTest, ListEntriesLeavingTheRootAreRefused) {
  const fs::path root = test::ScratchDir() / "root";
  test::WriteFile(root / "in/a.png", "x");
  test::WriteFile(root.parent_path() / "outside/secret.png", "x");
  test::WriteFile(root / "up.txt", "in/a.png\n../outside/secret.png\n");
  test::WriteFile(root / "abs.txt", "# absolute\n" + (root / "in/a.png").string() + "\n");
  test::WriteFile(root / "inside.txt", "in/../in/a.png\n");
  ImageEnumerationOptions options;
  options.root = root.string();
  try {
    EnumerateImages({(root / "up.txt").string()}, options);
    ADD_FAILURE() << "a '..' entry leaving the root was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("up.txt:2: '../outside/secret.png' leaves the root"));
  }
  for (const bool with_root : {true, false}) {
    try {
      EnumerateImages({(root / "abs.txt").string()},
                      with_root ? options : ImageEnumerationOptions{});
      ADD_FAILURE() << "an absolute entry was accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_THAT(
          e.what(),
          HasSubstr("abs.txt:2: '" + (root / "in/a.png").string() + "' is an absolute path"));
    }
  }
  const auto entries = EnumerateImages({(root / "inside.txt").string()}, options);
  ASSERT_EQ(entries.size(), 1u);
  EXPECT_EQ(entries[0].name, "in/a.png");
  EXPECT_EQ(entries[0].error, "");
}

TEST(ImageInputTest, UnusableNamesAreEntryErrors) {
  const fs::path dir = test::ScratchDir();
  test::WriteFile(dir / "back\\slash.png", "x");
  const auto entries = EnumerateImages({(dir / "back\\slash.png").string()});
  ASSERT_EQ(entries.size(), 1u);
  EXPECT_THAT(entries[0].error, HasSubstr("invalid image name"));
}

}  // namespace
}  // namespace ness
