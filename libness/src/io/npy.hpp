// SPDX-License-Identifier: MIT
// NumPy .npy (format 1.0, little endian, C order) encoding, and .npz archives: a zip file of
// .npy entries, STORED (no compression), with zlib's crc32 and a fixed 1980-01-01 timestamp so
// that the same arrays always give the same bytes. Internal to libness.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace ness::io {

struct NpyArray {
  std::string name;             // entry name without ".npy" ("keypoints")
  std::string descr;            // NumPy dtype string: "<f4", "<i8", "|u1"
  std::vector<uint64_t> shape;  // C order; {} for a scalar
  std::vector<uint8_t> data;    // raw little-endian elements, product(shape) * itemsize bytes
};

NpyArray MakeFloatArray(std::string name,
                        std::vector<uint64_t> shape,
                        const std::vector<float>& values);
NpyArray MakeInt64Array(std::string name,
                        std::vector<uint64_t> shape,
                        const std::vector<int64_t>& values);

// The bytes of one .npy file (header padded to a multiple of 64 bytes, as NumPy writes it).
std::vector<uint8_t> EncodeNpy(const NpyArray& array);

// The bytes of a .npz archive holding "<name>.npy" for each array, in the given order.
// Throws InvalidArgument when the archive would need ZIP64 (an entry or the total >= 4 GiB).
std::vector<uint8_t> EncodeNpz(const std::vector<NpyArray>& arrays);

}  // namespace ness::io
