// SPDX-License-Identifier: MIT
// The options convention of the API: `bool Check(std::string* error) const` says why options
// are invalid; ThrowIfInvalid turns that into the InvalidArgument the entry points throw.
#pragma once

#include <string>

#include "ness/error.hpp"

namespace ness::util {

// Throws InvalidArgument(the message of options.Check) when `options` are invalid.
template <typename Options>
void ThrowIfInvalid(const Options& options) {
  std::string error;
  if (!options.Check(&error)) throw InvalidArgument(error);
}

}  // namespace ness::util
