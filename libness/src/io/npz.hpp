// SPDX-License-Identifier: MIT
// NumPy .npz archives, both ways: writing a zip of .npy entries, STORED (no compression), with
// zlib's crc32 and a fixed 1980-01-01 timestamp so that the same arrays always give the same
// bytes; reading np.savez / np.savez_compressed archives (stored or deflated). Internal.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "libness/src/io/npy.hpp"

namespace ness::io {

// The bytes of a .npz archive holding "<name>.npy" for each array, in the given order.
// Throws InvalidArgument when the archive would need ZIP64 (an entry or the total >= 4 GiB).
std::vector<uint8_t> EncodeNpz(const std::vector<NpyArray>& arrays);

// The entries of a .npz archive by name without ".npy", as raw .npy bytes (parse them with
// ParseNpy). CRC-checked. Throws IoError naming the file (and the entry) on any problem.
std::map<std::string, std::string> ReadNpzEntries(const std::string& path);

}  // namespace ness::io
