// SPDX-License-Identifier: MIT
// Safetensors reader/writer: exact round trips, and hostile or damaged files (truncated, garbage,
// lying headers, overlapping or out-of-range offsets, random mutations) that must give IoError
// naming the file, never a crash or an out-of-bounds read (run under ASan in CI).
#include "host/nn/safetensors.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "ness/error.hpp"

#include "tests/test_util.hpp"

namespace ness::host::nn {
namespace {

using ::testing::HasSubstr;

TensorFile SampleFile(std::mt19937& rng) {
  TensorFile f;
  f.tensors["unet.a.weight"] = HostTensor::F32({4, 3, 3, 3}, test::RandomFloats(108, rng));
  f.tensors["unet.a.bias"] = HostTensor::F32({4}, test::RandomFloats(4, rng));
  f.tensors["unet.bn.num_batches_tracked"] = HostTensor::I64({}, {123456789012345LL});
  f.tensors["empty"] = HostTensor::F32({0, 5});
  f.tensors["ints"] = HostTensor::I64({2, 2}, {-1, 0, 1, int64_t(1) << 62});
  f.metadata["format"] = "pt";
  return f;
}

// A file made of an 8-byte length, the given header text and `data_bytes` zero bytes.
std::vector<uint8_t> Raw(const std::string& header,
                         size_t data_bytes,
                         uint64_t length_override = 0) {
  const uint64_t len = length_override ? length_override : header.size();
  std::vector<uint8_t> out(8 + header.size() + data_bytes, 0);
  for (int i = 0; i < 8; ++i) out[i] = static_cast<uint8_t>(len >> (8 * i));
  std::memcpy(out.data() + 8, header.data(), header.size());
  return out;
}

std::string ParseError(const std::vector<uint8_t>& bytes) {
  try {
    ParseSafetensors(bytes, "hostile.safetensors");
  } catch (const IoError& e) {
    return e.what();
  }
  return "";
}

void ExpectSameFile(const TensorFile& a, const TensorFile& b) {
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  for (const auto& [name, t] : a.tensors) {
    ASSERT_TRUE(b.tensors.count(name)) << name;
    const HostTensor& u = b.tensors.at(name);
    EXPECT_EQ(t.dtype, u.dtype) << name;
    EXPECT_EQ(t.shape, u.shape) << name;
    EXPECT_EQ(t.f32, u.f32) << name;  // bitwise: exact float equality
    EXPECT_EQ(t.i64, u.i64) << name;
  }
  EXPECT_EQ(a.metadata, b.metadata);
}

TEST(SafetensorsTest, RoundTripThroughFileIsExact) {
  auto rng = test::TestRng();
  const TensorFile f = SampleFile(rng);
  const auto dir = test::ScratchDir();
  const std::string path = (dir / "model.safetensors").string();
  WriteSafetensors(path, f);
  ExpectSameFile(f, ReadSafetensors(path));
  // Only the final file remains (the temporary was renamed).
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);
  // Overwriting replaces the content.
  TensorFile g;
  g.tensors["x"] = HostTensor::F32({1}, {2.5f});
  WriteSafetensors(path, g);
  ExpectSameFile(g, ReadSafetensors(path));
}

TEST(SafetensorsTest, LayoutFollowsTheFormat) {
  TensorFile f;
  f.tensors["b"] = HostTensor::F32({2}, {1.0f, -2.0f});
  f.tensors["a"] = HostTensor::I64({}, {7});
  const auto bytes = SerializeSafetensors(f);
  uint64_t len = 0;
  for (int i = 7; i >= 0; --i) len = (len << 8) | bytes[i];
  EXPECT_EQ(len % 8, 0u);
  const std::string header(bytes.begin() + 8, bytes.begin() + 8 + len);
  EXPECT_THAT(header, HasSubstr("\"a\":{\"data_offsets\":[0,8],\"dtype\":\"I64\",\"shape\":[]}"));
  EXPECT_THAT(header, HasSubstr("\"b\":{\"data_offsets\":[8,16],\"dtype\":\"F32\",\"shape\":[2]}"));
  ASSERT_EQ(bytes.size(), 8 + len + 16);
  int64_t a = 0;
  std::memcpy(&a, bytes.data() + 8 + len, 8);
  EXPECT_EQ(a, 7);
  float b1 = 0;
  std::memcpy(&b1, bytes.data() + 8 + len + 12, 4);
  EXPECT_EQ(b1, -2.0f);
}

TEST(SafetensorsTest, AcceptsHandWrittenHeaderWithPaddingAndAnyOrder) {
  // Entries out of offset order, trailing spaces, metadata first.
  const std::string h =
      "{\"__metadata__\":{\"k\":\"v\"},\"y\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[4,"
      "8]},"
      "\"x\":{\"dtype\":\"F32\",\"shape\":[],\"data_offsets\":[0,4]}}   ";
  auto bytes = Raw(h, 8);
  const float x = 1.5f, y = -3.0f;
  std::memcpy(bytes.data() + 8 + h.size(), &x, 4);
  std::memcpy(bytes.data() + 8 + h.size() + 4, &y, 4);
  const TensorFile f = ParseSafetensors(bytes, "ok");
  EXPECT_EQ(f.tensors.at("x").f32, std::vector<float>{1.5f});
  EXPECT_EQ(f.tensors.at("y").f32, std::vector<float>{-3.0f});
  EXPECT_EQ(f.metadata.at("k"), "v");
}

TEST(SafetensorsTest, MissingFileNamesThePath) {
  const std::string path = (test::ScratchDir() / "nope.safetensors").string();
  try {
    ReadSafetensors(path);
    FAIL() << "no exception";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path));
  }
}

TEST(SafetensorsTest, WriteIntoMissingDirectoryFails) {
  TensorFile f;
  f.tensors["x"] = HostTensor::F32({1}, {1.0f});
  const std::string path = (test::ScratchDir() / "no" / "such" / "dir.safetensors").string();
  EXPECT_THROW(WriteSafetensors(path, f), IoError);
}

TEST(SafetensorsTest, WriterRejectsInconsistentTensors) {
  TensorFile f;
  f.tensors["x"] = HostTensor::F32({3});
  f.tensors["x"].f32.pop_back();
  EXPECT_THROW(SerializeSafetensors(f), InvalidArgument);
}

struct HostileCase {
  const char* label;
  std::vector<uint8_t> bytes;
  const char* expected;  // a substring of the message
};

TEST(SafetensorsTest, HostileHeadersGiveClearErrors) {
  const std::string ok_entry = "{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[0,8]}";
  std::vector<HostileCase> cases = {
      {"empty", {}, "shorter than the 8-byte"},
      {"seven bytes", {1, 2, 3, 4, 5, 6, 7}, "shorter than the 8-byte"},
      {"length past end", Raw("{}", 0, 3), "exceeds the 2 bytes"},
      {"huge length", Raw("{}", 0, uint64_t(1) << 63), "exceeds"},
      {"max length", Raw("{}", 0, ~uint64_t(0)), "exceeds"},
      {"not json", Raw("{garbage!", 0), "not valid JSON"},
      {"not an object", Raw("[1, 2]", 0), "does not start with '{'"},
      {"truncated json", Raw("{\"x\":{\"dtype\":\"F3", 0), "not valid JSON"},
      {"invalid utf8", Raw("{\"\xff\xfe\":1}", 0), "not valid JSON"},
      {"deep nesting", Raw("{\"x\":{\"shape\":[[[[[[1]]]]]]}}", 0), "nested deeper"},
      {"duplicate name", Raw("{\"x\":" + ok_entry + ",\"x\":" + ok_entry + "}", 8), "twice"},
      {"entry not object", Raw("{\"x\":5}", 0), "not an object"},
      {"missing offsets", Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[]}}", 4), "needs dtype"},
      {"unknown field",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[],\"data_offsets\":[0,4],\"z\":1}}", 4),
       "unknown field"},
      {"f16",
       Raw("{\"x\":{\"dtype\":\"F16\",\"shape\":[2],\"data_offsets\":[0,4]}}", 4),
       "unsupported dtype \"F16\""},
      {"dtype number",
       Raw("{\"x\":{\"dtype\":1,\"shape\":[2],\"data_offsets\":[0,4]}}", 4),
       "dtype is not a string"},
      {"negative dim",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[-1],\"data_offsets\":[0,4]}}", 4),
       "is not >= 0"},
      {"float dim",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[1.5],\"data_offsets\":[0,4]}}", 4),
       "is not >= 0"},
      {"overflowing shape",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[1099511627776,1099511627776,16],"
           "\"data_offsets\":[0,0]}}",
           0),
       "overflows"},
      {"wrapping shape",
       Raw("{\"x\":{\"dtype\":\"I64\",\"shape\":[2305843009213693952],\"data_offsets\":[0,0]}}", 0),
       "too large"},
      {"shape not array",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":2,\"data_offsets\":[0,8]}}", 8),
       "shape is not an array"},
      {"offsets triple",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[0,8,9]}}", 8),
       "not a pair"},
      {"negative offset",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[-8,0]}}", 8),
       "not a pair"},
      {"reversed",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[0],\"data_offsets\":[8,0]}}", 8),
       "reversed"},
      {"past the end",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[4,12]}}", 8),
       "past the end"},
      {"huge offsets",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[18446744073709551608,0]}}",
           8),
       "reversed"},
      {"size mismatch",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[3],\"data_offsets\":[0,8]}}", 8),
       "need 3 x 4 bytes"},
      {"overlap",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[0,8]},"
           "\"y\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[4,12]}}",
           12),
       "overlaps"},
      {"same range twice",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[0,8]},"
           "\"y\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[0,8]}}",
           8),
       "overlaps"},
      {"hole",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[4,8]}}", 8),
       "belong to no tensor"},
      {"trailing bytes",
       Raw("{\"x\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}}", 8),
       "last 4 data bytes"},
      {"metadata not object", Raw("{\"__metadata__\":[]}", 0), "__metadata__ is not an object"},
      {"metadata number", Raw("{\"__metadata__\":{\"a\":1}}", 0), "not a string"},
  };
  for (const auto& c : cases) {
    const std::string message = ParseError(c.bytes);
    EXPECT_THAT(message, HasSubstr(c.expected)) << c.label;
    EXPECT_THAT(message, HasSubstr("hostile.safetensors")) << c.label;
  }
}

// Every truncation and many random mutations of a valid file: parse cleanly or throw IoError.
TEST(SafetensorsTest, DamagedFilesNeverCrash) {
  auto rng = test::TestRng();
  const auto good = SerializeSafetensors(SampleFile(rng));
  int parsed = 0, rejected = 0;
  auto attempt = [&](const std::vector<uint8_t>& bytes) {
    try {
      const TensorFile f = ParseSafetensors(bytes, "damaged");
      for (const auto& [name, t] : f.tensors) {
        const size_t n = t.dtype == DType::kF32 ? t.f32.size() : t.i64.size();
        ASSERT_EQ(static_cast<int64_t>(n), t.NumElements()) << name;
      }
      ++parsed;
    } catch (const IoError&) {
      ++rejected;
    }
  };
  for (size_t len = 0; len < good.size(); ++len)
    attempt(std::vector<uint8_t>(good.begin(), good.begin() + len));
  uint64_t header_len = 0;
  for (int i = 7; i >= 0; --i) header_len = (header_len << 8) | good[i];
  std::uniform_int_distribution<size_t> in_header(0, 8 + header_len - 1);
  std::uniform_int_distribution<int> byte(0, 255);
  const std::string digits = "0123456789,[]{}\":-";
  std::uniform_int_distribution<size_t> pick(0, digits.size() - 1);
  for (int iter = 0; iter < 3000; ++iter) {
    auto bytes = good;
    const int edits = 1 + iter % 3;
    for (int e = 0; e < edits; ++e) {
      const size_t at = in_header(rng);
      bytes[at] =
          iter % 2 ? static_cast<uint8_t>(byte(rng)) : static_cast<uint8_t>(digits[pick(rng)]);
    }
    attempt(bytes);
  }
  // The whole file of garbage.
  for (int iter = 0; iter < 200; ++iter) {
    std::vector<uint8_t> bytes(1 + iter * 3);
    for (auto& b : bytes) b = static_cast<uint8_t>(byte(rng));
    attempt(bytes);
  }
  EXPECT_GT(rejected, 1000);
  EXPECT_GE(parsed, 0);
}

TEST(SafetensorsTest, GarbageFileOnDiskNamesThePath) {
  const std::string path = (test::ScratchDir() / "garbage.safetensors").string();
  {
    std::ofstream out(path, std::ios::binary);
    out << "this is not a safetensors file at all";
  }
  try {
    ReadSafetensors(path);
    FAIL() << "no exception";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path));
    EXPECT_THAT(e.what(), HasSubstr("header length"));
  }
}

}  // namespace
}  // namespace ness::host::nn
