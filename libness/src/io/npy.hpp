// SPDX-License-Identifier: MIT
// NumPy .npy files (format 1.0, little endian, C order), both ways: NpyArray is an array in its
// encoded form (dtype string and raw bytes) for writing; DecodedNpyArray is what reading gives
// (numbers as doubles, or strings), NpyContent a whole file incl. object arrays. Internal.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace ness::io {

// ---- writing ----

struct NpyArray {
  std::string name;             // entry name without ".npy" ("keypoints")
  std::string descr;            // NumPy dtype string: "<f4", "<i8", "|u1"
  std::vector<uint64_t> shape;  // C order; {} for a scalar
  std::vector<uint8_t> data;    // raw little-endian elements, product(shape) * itemsize bytes
  std::map<std::string, double> attributes;  // hdf5 only: float64 attributes of the dataset
};

NpyArray MakeFloatArray(std::string name,
                        std::vector<uint64_t> shape,
                        const std::vector<float>& values);
// "<f2": the values rounded to float16 (nearest, ties to even: FloatToHalf).
NpyArray MakeHalfArray(std::string name,
                       std::vector<uint64_t> shape,
                       const std::vector<float>& values);
NpyArray MakeDoubleArray(std::string name,
                         std::vector<uint64_t> shape,
                         const std::vector<double>& values);
NpyArray MakeInt64Array(std::string name,
                        std::vector<uint64_t> shape,
                        const std::vector<int64_t>& values);

// The bytes of one .npy file (header padded to a multiple of 64 bytes, as NumPy writes it).
std::vector<uint8_t> EncodeNpy(const NpyArray& array);

// ---- reading ----

struct DecodedNpyArray {
  std::vector<int> shape;
  std::vector<double> data;          // numeric dtypes, row-major (C order), converted to double
  std::vector<std::string> strings;  // string dtypes ('<U', '|S'), UTF-8, C order
};

// One element of an object array (dtype 'O'): None, a number, a string or a numeric array.
struct NpyValue {
  enum Kind { kNone, kNumber, kString, kArray, kOther };
  Kind kind = kNone;
  double number = 0;
  std::string text;
  DecodedNpyArray array;
};

// The content of one .npy file: a numeric / string array, or an object array.
struct NpyContent {
  bool is_object = false;
  DecodedNpyArray array;          // !is_object
  std::vector<int> shape;         // is_object: shape of the object array
  std::vector<NpyValue> objects;  // is_object: elements in C order
};

// Parses the bytes of a .npy file; `what` names the source in error messages. Throws IoError.
NpyContent ParseNpy(const std::string& bytes, const std::string& what);

// A numeric .npy file. Throws IoError naming the file on any problem.
DecodedNpyArray ReadNpyArray(const std::string& path);

// The numeric arrays inside a pickled dict saved by np.save (allow_pickle), by key; non-array
// values are skipped. Throws IoError naming the file on any problem.
std::map<std::string, DecodedNpyArray> ReadNpyPickledDict(const std::string& path);

// ---- shared with the pickle interpreter (libness/src/io/pickle.hpp) ----

// Decodes `count` elements of dtype `descr` ('<f8', '|u1', '<U12', '|S5', '|b1', ...) from raw
// little-endian bytes into out->data (numbers) or out->strings (string dtypes).
void DecodeNpyElements(const std::string& raw,
                       const std::string& descr,
                       size_t count,
                       const std::string& what,
                       DecodedNpyArray* out);

// The product of `shape`, refused when it exceeds `limit` (the elements the data can hold).
size_t NpyElementCount(const std::vector<int>& shape, size_t limit, const std::string& what);

// The whole of a file as bytes. Throws IoError("cannot open '<path>'").
std::string ReadFileBytes(const std::string& path);

}  // namespace ness::io
