// SPDX-License-Identifier: MIT
// The tuned-parameters JSON that `ness eval homography|pose --tune` writes and `--params` reads.
#include <fstream>
#include <nlohmann/json.hpp>

#include "ness/error.hpp"

#include "cli/commands.hpp"

namespace ness::cli {

TunedParams ReadTunedParams(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open tuned parameters");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw IoError(path + ": not valid JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("lowe_ratio") || !j["lowe_ratio"].is_number() ||
      !j.contains("inlier_threshold_px") || !j["inlier_threshold_px"].is_number())
    throw IoError(path + ": needs numbers 'lowe_ratio' and 'inlier_threshold_px'");
  TunedParams p;
  p.ratio = j["lowe_ratio"].get<double>();
  p.threshold_px = j["inlier_threshold_px"].get<double>();
  if (!(p.ratio > 0 && p.ratio <= 1) || !(p.threshold_px > 0))
    throw IoError(path + ": 'lowe_ratio' must be in (0, 1] and 'inlier_threshold_px' > 0");
  return p;
}

}  // namespace ness::cli
