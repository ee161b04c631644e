// SPDX-License-Identifier: MIT
// StabilityOptions: derived sizes and validation (docs/algorithm.md section 5).
#include <cmath>
#include <sstream>

#include "ness/stability.hpp"

namespace ness {

int StabilityOptions::scaled_patch_size() const {
  return static_cast<int>(std::floor(patch_size() * scale_factor)) / 2 * 2 + 1;
}

namespace {

template <typename T>
bool Fail(std::string* error, const char* name, T value, const char* constraint) {
  if (error != nullptr) {
    std::ostringstream out;
    out << "Invalid StabilityOptions::" << name << " = " << value
        << ". Violated constraint: " << constraint;
    *error = out.str();
  }
  return false;
}

}  // namespace

bool StabilityOptions::Check(std::string* error) const {
  // The kernels keep the central window's argmax index in a byte and unroll the patch loops.
  if (nms_size < 1 || nms_size % 2 == 0 || nms_size > 15)
    return Fail(error, "nms_size", nms_size, "nms_size is odd and in [1, 15]");
  if (border < 1 || border > 8) return Fail(error, "border", border, "border in [1, 8]");
  if (!(scale_factor > 1.0) || !(scale_factor <= 8.0))
    return Fail(error, "scale_factor", scale_factor, "1 < scale_factor <= 8");
  if (scaled_patch_size() < patch_size() + 2)
    return Fail(error,
                "scale_factor",
                scale_factor,
                "the scaled patch size ps = floor(p * d) // 2 * 2 + 1 >= p + 2");
  if (num_homographies < 1 || num_homographies > 100000)
    return Fail(error, "num_homographies", num_homographies, "num_homographies in [1, 100000]");
  if (!std::isfinite(shi_threshold))
    return Fail(error, "shi_threshold", shi_threshold, "shi_threshold is finite");
  if (!(repeat_epsilon > 0.0f) || !std::isfinite(repeat_epsilon))
    return Fail(error, "repeat_epsilon", repeat_epsilon, "repeat_epsilon > 0 and finite");
  return true;
}

}  // namespace ness
