// SPDX-License-Identifier: MIT
// The tuned-parameters JSON that `ness eval homography|pose --tune` writes and `--params` reads.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>

#include "ness/error.hpp"

#include "cli/commands.hpp"

namespace ness::cli {

TunedParams ReadTunedParams(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw IoError(path + ": cannot open tuned parameters (" +
                  (std::filesystem::exists(path, ec) ? "not a regular file" : "no such file") +
                  ")");
  }
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || size > (1u << 20)) throw IoError(path + ": not a tuned-parameters file (over 1 MiB)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open tuned parameters");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  nlohmann::json j;
  try {
    // The whole file must be one JSON value: `in >> j` would stop after the first value and
    // accept anything behind it.
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw IoError(path + ": not valid JSON: " + e.what());
  }
  if (!j.is_object() || !j.contains("lowe_ratio") || !j["lowe_ratio"].is_number() ||
      !j.contains("inlier_threshold_px") || !j["inlier_threshold_px"].is_number())
    throw IoError(path + ": needs numbers 'lowe_ratio' and 'inlier_threshold_px'");
  TunedParams p;
  p.ratio = j["lowe_ratio"].get<double>();
  p.threshold_px = j["inlier_threshold_px"].get<double>();
  if (!(p.ratio > 0 && p.ratio <= 1) || !(p.threshold_px > 0 && p.threshold_px <= 1000))
    throw IoError(path + ": 'lowe_ratio' must be in (0, 1] and 'inlier_threshold_px' in (0, 1000]");
  return p;
}

}  // namespace ness::cli
