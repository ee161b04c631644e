// SPDX-License-Identifier: MIT
// Validation of FundamentalOptions / EssentialOptions and the UsacPreset names.
#include <cmath>
#include <sstream>

#include "ness/error.hpp"
#include "ness/eval/pose.hpp"

#include "base/util/enum_names.hpp"

namespace ness {
namespace {

bool Fail(std::string* error, const char* type, const char* field, double value, const char* rule) {
  if (error) {
    std::ostringstream s;
    s << "Invalid " << type << "::" << field << " = " << value << ". Violated constraint: " << rule;
    *error = s.str();
  }
  return false;
}

template <typename Options>
bool CheckCommon(const Options& o, const char* type, std::string* error) {
  if (!(o.threshold_px > 0) || !std::isfinite(o.threshold_px)) {
    return Fail(error, type, "threshold_px", o.threshold_px, "threshold_px > 0 and finite");
  }
  if (!(o.confidence > 0 && o.confidence < 1)) {
    return Fail(error, type, "confidence", o.confidence, "0 < confidence < 1");
  }
  if (o.max_iterations < 1) {
    return Fail(error, type, "max_iterations", o.max_iterations, "max_iterations >= 1");
  }
  if (o.min_matches < 8) {
    return Fail(error, type, "min_matches", o.min_matches, "min_matches >= 8");
  }
  if (o.min_inliers < 5) {
    return Fail(error, type, "min_inliers", o.min_inliers, "min_inliers >= 5");
  }
  return true;
}

constexpr util::EnumName<UsacPreset> kPresetNames[] = {
    {UsacPreset::kDefault, "default"},
    {UsacPreset::kAccurate, "accurate"},
    {UsacPreset::kMagsac, "magsac"},
};

}  // namespace

std::string ToString(UsacPreset preset) { return util::NameOf(kPresetNames, preset, "unknown"); }

UsacPreset ParseUsacPreset(const std::string& name) {
  if (const auto preset = util::ValueNamed(kPresetNames, name)) return *preset;
  throw InvalidArgument("unknown USAC preset '" + name +
                        "' (valid: " + util::NameList(kPresetNames) + ")");
}

bool FundamentalOptions::Check(std::string* error) const {
  return CheckCommon(*this, "FundamentalOptions", error);
}

bool EssentialOptions::Check(std::string* error) const {
  return CheckCommon(*this, "EssentialOptions", error);
}

}  // namespace ness
