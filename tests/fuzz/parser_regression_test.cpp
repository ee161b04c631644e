// SPDX-License-Identifier: MIT
// The parser failures the fuzz targets found (docs/reliability.md, section Fuzzing), one test
// each: the input is refused with a ness::Error naming the problem, never a crash, a foreign
// exception, an allocation the file's size does not justify or a silently damaged result. The
// inputs themselves are kept in fuzz/corpus/<target>/crash-* and replayed by
// fuzz/<target>_corpus_test.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <vector>

#include "ness/error.hpp"
#include "ness/eval/eval_result.hpp"
#include "ness/eval/pose_pairs.hpp"
#include "ness/feature_io.hpp"
#include "ness/image_input.hpp"

#include "host/nn/safetensors.hpp"
#include "libness/src/io/npy.hpp"
#include "libness/src/io/npz.hpp"
#include "libness/src/io/pickle.hpp"
#include "tests/test_util.hpp"

namespace ness {
namespace {

namespace fs = std::filesystem;

// A version-1.0 .npy file with header dict `header` and `data` behind it.
std::string Npy(const std::string& header, const std::string& data = "") {
  std::string h = header;
  while ((10 + h.size() + 1) % 64 != 0) h += ' ';
  h += '\n';
  std::string out = "\x93NUMPY\x01";
  out += '\0';
  out += static_cast<char>(h.size() & 0xff);
  out += static_cast<char>(h.size() >> 8);
  return out + h + data;
}

// The calibration target's first input: a shape entry that is no number made std::stoi throw
// std::invalid_argument out of the reader.
TEST(NpyRegressionTest, ShapeEntryThatIsNoNumberIsAnIoError) {
  const std::string bytes = Npy("{'descr': '<f8', 'fortran_order': False, 'shape': (2, x), }");
  EXPECT_NE(
      test::ErrorOf([&] { io::ParseNpy(bytes, "f.npy"); }).find("f.npy: .npy shape entry 'x'"),
      std::string::npos);
  EXPECT_NE(test::ErrorOf([&] {
              io::ParseNpy(Npy("{'descr': '<f8', 'shape': (1,), }"), "f.npy");
            }).find("lacks 'fortran_order'"),
            std::string::npos);
  EXPECT_NE(test::ErrorOf([&] {
              io::ParseNpy(Npy("{'descr': '<f8', 'fortran_order': 1, 'shape': (1,), }"), "f.npy");
            }).find("'fortran_order' is not True or False"),
            std::string::npos);
  EXPECT_NE(test::ErrorOf([&] {
              io::ParseNpy(
                  Npy("{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999,), }"),
                  "f.npy");
            }).find("is not an integer in [0, 2^31)"),
            std::string::npos);
}

// 65536^4 = 2^64 elements wrapped to 0 in size_t: the reader returned an "empty" array whose
// shape claims 2^64 elements.
TEST(NpyRegressionTest, ShapeWhoseProductOverflowsIsRefused) {
  const std::string bytes =
      Npy("{'descr': '<f8', 'fortran_order': False, 'shape': (65536, 65536, 65536, 65536), }",
          std::string(64, '\0'));
  EXPECT_NE(test::ErrorOf([&] {
              io::ParseNpy(bytes, "f.npy");
            }).find("f.npy: the array's shape holds more elements than its data"),
            std::string::npos);
}

// TUPLE1 on an empty stack read before the stack's storage.
TEST(NpyRegressionTest, PickleTupleOnEmptyStackIsAnIoError) {
  const std::string pickle = "\x80\x02\x85.";
  EXPECT_NE(test::ErrorOf([&] {
              io::ParsePickledArrayDict(pickle, "p.pkl");
            }).find("p.pkl: malformed pickle (stack underflow)"),
            std::string::npos);
}

// A list appended to itself through the memo: the reference cycle leaked every object of the
// parse (LeakSanitizer reports it in the sanitizer build, scripts/run_tests.sh --sanitizers).
TEST(NpyRegressionTest, PickleSelfReferenceIsParsedWithoutALeak) {
  // PROTO 2, EMPTY_LIST, BINPUT 0, BINGET 0, APPEND; EMPTY_DICT, BINPUT 1, BINGET 1, APPEND, STOP.
  const std::string pickle(
      "\x80\x02]q\0h\0a}q\x01h\x01"
      "a.",
      15);
  const auto dict = io::ParsePickledArrayDict(pickle, "p.pkl");
  EXPECT_TRUE(dict.empty());
}

// Lists sharing their items through the memo: FindDict walked every path, 64^8 of them here.
TEST(NpyRegressionTest, PickleWithSharedNestedListsIsSearchedOnce) {
  std::string pickle = "\x80\x02";
  pickle += std::string("]q\0", 3);  // memo 0: the innermost list
  for (int level = 1; level <= 8; ++level) {
    pickle += "(";
    for (int k = 0; k < 64; ++k) pickle += std::string("h") + static_cast<char>(level - 1);
    pickle += "l";
    pickle += std::string("q") + static_cast<char>(level);
  }
  pickle += ".";
  EXPECT_NE(test::ErrorOf([&] {
              io::ParsePickledArrayDict(pickle, "p.pkl");
            }).find("p.pkl: the pickle holds no dict"),
            std::string::npos);
}

// A deflated entry declaring 4 GiB - 2 bytes from 1 byte of data was allocated before inflating.
TEST(NpyRegressionTest, NpzEntryDeclaringAHugeSizeIsRefusedBeforeAllocating) {
  std::string zip;
  auto put16 = [&](uint32_t v) {
    zip += static_cast<char>(v & 0xff);
    zip += static_cast<char>((v >> 8) & 0xff);
  };
  auto put32 = [&](uint32_t v) {
    put16(v & 0xffff);
    put16(v >> 16);
  };
  const std::string name = "a.npy";
  const uint32_t usize = 0xfffffffeu;
  zip += "PK\x03\x04";
  put16(20), put16(0), put16(8), put32(0), put32(0), put32(1), put32(usize);
  put16(static_cast<uint32_t>(name.size())), put16(0);
  zip += name + "x";
  const uint32_t cd = static_cast<uint32_t>(zip.size());
  zip += "PK\x01\x02";
  put16(20), put16(20), put16(0), put16(8), put32(0), put32(0), put32(1), put32(usize);
  put16(static_cast<uint32_t>(name.size())), put16(0), put16(0), put16(0), put16(0), put32(0);
  put32(0);
  zip += name;
  const uint32_t cd_size = static_cast<uint32_t>(zip.size()) - cd;
  zip += "PK\x05\x06";
  put16(0), put16(0), put16(1), put16(1), put32(cd_size), put32(cd), put16(0);
  const fs::path path = test::ScratchDir() / "bomb.npz";
  test::WriteFile(path, zip);
  EXPECT_NE(test::ErrorOf([&] {
              io::ReadNpzEntries(path.string());
            }).find("entry 'a.npy': corrupt sizes"),
            std::string::npos);
}

// A PNG declaring 4294967295 x 4294967295: the pixel count (over 2^63) was converted to long
// long for the message (undefined behaviour; -9223372036854775808 on x86).
TEST(ImageRegressionTest, HugeDeclaredSizeIsReportedExactly) {
  const std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + std::string("\0\0\0\x0dIHDR", 8) +
                          std::string("\xff\xff\xff\xff\xff\xff\xff\xff", 8) +
                          std::string("\x08\x02\0\0\0\0\0\0\0", 9);
  const fs::path path = test::ScratchDir() / "huge.png";
  test::WriteFile(path, png);
  EXPECT_NE(test::ErrorOf([&] {
              LoadImage(path.string());
            }).find("declares 4294967295 x 4294967295 (18446744065119617025 pixels)"),
            std::string::npos);
}

// 128 bytes of 0xD9 then "DICM": OpenCV handed it to its DICOM decoder, whose libgdcm aborted
// the process on an assertion. Only the formats ness lists reach a decoder now.
TEST(ImageRegressionTest, DicomPreambleIsRefusedBeforeAnyDecoder) {
  const fs::path source = fs::path(test::SourceDir()) / "fuzz/corpus/image/crash-dicom-gdcm-assert";
  ASSERT_TRUE(fs::is_regular_file(source)) << source;
  EXPECT_NE(
      test::ErrorOf([&] {
        LoadImage(source.string());
      }).find("not a recognised image format (ness reads JPEG, PNG, PNM, BMP, TIFF and WebP)"),
      std::string::npos);
}

// A JPEG without Huffman tables (Motion-JPEG, decoded by OpenCV) whose frame, behind a bad APP0
// length the header reader stops at, declares 65287 x 33022: OpenCV's imdecode threw a
// cv::Exception (its own pixel limit) out of LoadImage, which is no ness::Error.
TEST(ImageRegressionTest, OpenCvRefusalOfAJpegIsAnIoError) {
  const fs::path source =
      fs::path(test::SourceDir()) / "fuzz/corpus/image/crash-mjpeg-opencv-size-exception";
  ASSERT_TRUE(fs::is_regular_file(source)) << source;
  for (bool accept_corrupt : {false, true}) {
    ImageLoadOptions options;
    options.accept_corrupt = accept_corrupt;
    EXPECT_THROW(LoadImage(source.string(), options), IoError) << accept_corrupt;
  }
}

// rot0 = 1e300 is an integer, but not one an int holds (undefined behaviour in the conversion).
TEST(PosePairsRegressionTest, HugeQuarterTurnIsReducedModuloFour) {
  std::string line = "a.jpg b.jpg 1e300 -5 ";
  for (int k = 0; k < 2; ++k) line += "500 0 320 0 500 240 0 0 1 ";
  line += "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n";
  const fs::path path = test::ScratchDir() / "pairs.txt";
  test::WriteFile(path, line);
  const auto pairs = LoadPosePairs(path.string());
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].rot0, 0);  // 1e300 = 2^2 * ..., divisible by 4
  EXPECT_EQ(pairs[0].rot1, 3);  // -5 = -2 * 4 + 3
}

// A progressive JPEG frame header (64072 x 65496) behind a few extraneous bytes: the header
// reader stopped at them, libjpeg skips them, and with --accept-corrupt it allocated the
// frame's coefficients (over 2 GiB) before the pixel limit was ever checked.
TEST(ImageRegressionTest, JpegFrameHeaderBehindExtraneousBytesIsChecked) {
  const fs::path source =
      fs::path(test::SourceDir()) / "fuzz/corpus/image/crash-jpeg-bytes-before-sof";
  ASSERT_TRUE(fs::is_regular_file(source)) << source;
  ImageLoadOptions options;
  options.accept_corrupt = true;
  EXPECT_NE(test::ErrorOf([&] {
              LoadImage(source.string(), options);
            }).find("the JPEG header declares 64072 x 65496 (4196459712 pixels), more than"),
            std::string::npos);
}

// A CSV header naming a column twice: the row's field count was checked against the distinct
// names (5), and the last column's index (7) then read past the row.
TEST(PosePairsRegressionTest, RepeatedHeaderColumnIsRefused) {
  const fs::path path = test::ScratchDir() / "pairs.csv";
  test::WriteFile(path,
                  "scene_name,image1,image2,calib1,image1,image2,calib1,calib2\n"
                  "s,a.jpg,b.jpg,c.npz,c.npz\n");
  EXPECT_NE(test::ErrorOf([&] {
              LoadPosePairs(path.string(), "", PoseLayout::kMegaDepth);
            }).find("pairs.csv:1: header repeats column 'image1'"),
            std::string::npos);
}

// A number beyond double: nlohmann::json threw its out_of_range (406), not a parse_error, and
// the exception left the reader.
TEST(EvalResultRegressionTest, NumberBeyondDoubleIsAnIoError) {
  EXPECT_NE(test::ErrorOf([&] {
              ParseEvalResult("{\"num_pairs\": 22222222222222222222E2222}", "r.json");
            }).find("r.json: not valid JSON"),
            std::string::npos);
}

// A header naming a tensor twice: the duplicate was reported by an exception thrown through
// nlohmann's callback parser, which ends in std::terminate.
TEST(SafetensorsRegressionTest, TensorNamedTwiceIsAnIoError) {
  const std::string json = R"({"w":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},)"
                           R"("w":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})";
  std::string file(8, '\0');
  file[0] = static_cast<char>(json.size());
  file += json + std::string(4, '\0');
  const std::vector<uint8_t> bytes(file.begin(), file.end());
  EXPECT_NE(test::ErrorOf([&] {
              host::nn::ParseSafetensors(bytes, "m.safetensors");
            }).find("header names tensor 'w' twice"),
            std::string::npos);
}

// An HDF5 file whose object header is damaged: H5Ovisit failed, its status was not checked, and
// --resume went on with the images it had listed before the failure (none here).
TEST(Hdf5RegressionTest, ResumingADamagedFileIsRefusedAndLeavesItAsItWas) {
  const fs::path source =
      fs::path(test::SourceDir()) / "fuzz/corpus/hdf5/crash-damaged-object-header";
  const std::string bytes = test::ReadFile(source).substr(1);  // the fuzz target's selector byte
  ASSERT_GT(bytes.size(), 100u) << source;
  const fs::path dir = test::ScratchDir();
  const fs::path out = dir / "features.h5";
  test::WriteFile(out, bytes);
  FeatureWriterOptions options;
  options.output = out.string();
  options.resume = true;
  options.attributes = {{"detector", "shi-tomasi"}, {"num_keypoints", "2048"}};
  EXPECT_NE(test::ErrorOf([&] {
              FeatureWriter::Create(options);
            }).find(out.string() + ": cannot list the images of the HDF5 file (a damaged file?)"),
            std::string::npos);
  EXPECT_EQ(test::ReadFile(out), bytes);
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(dir)) left.push_back(e.path().filename().string());
  EXPECT_EQ(left, std::vector<std::string>{"features.h5"});
}

}  // namespace
}  // namespace ness
