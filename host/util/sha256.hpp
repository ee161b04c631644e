// SPDX-License-Identifier: MIT
// SHA-256 (FIPS 180-4) of a byte string, as lowercase hex. Used to key the program cache and to
// verify the kernel hashes that CMake embeds at build time.
#pragma once

#include <string>
#include <string_view>

namespace ness::host {

std::string Sha256Hex(std::string_view data);

}  // namespace ness::host
