// SPDX-License-Identifier: MIT
// The result of one evaluation run (one method on one dataset), as `ness eval` writes it and
// `ness report` reads it. JSON layout (every key at top level; docs/evaluation.md section 1):
//   method, dataset, protocol ("homography" | "pose"), num_pairs, num_failures,
//   parameters {name: number|string}, timing {name: seconds}, versions {name: string},
//   summaries, e.g. h_maa {all, illumination, viewpoint} / r_maa {all, ...} / t_maa {...} /
//     localization_error {all, ...} (px),
//   curves, e.g. mma / repeatability / h_acc / r_acc / t_acc:
//     {"thresholds": [...], "all": [...], "illumination": [...], ...}.
// Readers also accept a bare number for a summary ({"all": x}) and a bare array for a curve
// (thresholds 1, 2, ..., n).
#pragma once

#include <map>
#include <string>
#include <vector>

namespace ness {

struct Curve {
  std::vector<double> thresholds;                     // px or degrees, increasing
  std::map<std::string, std::vector<double>> values;  // split -> one value per threshold
};

struct EvalResult {
  std::string method;    // e.g. "shi-tomasi+rootsift"
  std::string dataset;   // e.g. "hpatches-test"
  std::string protocol;  // "homography" or "pose"
  int num_pairs = 0;     // every evaluated pair, failures included
  int num_failures = 0;  // pairs whose estimation failed or threw
  std::map<std::string, double> numeric_parameters;
  std::map<std::string, std::string> text_parameters;
  std::map<std::string, double> timing;  // seconds
  std::map<std::string, std::string> versions;
  // Summary metrics: key ("h_maa", "r_maa", "t_maa": in [0, 1]; "localization_error": px; counts
  // such as "split_pairs") -> split ("all", ...) -> value (NaN where undefined).
  std::map<std::string, std::map<std::string, double>> summaries;
  // Curves: key ("mma", "repeatability", "h_acc", "r_acc", "t_acc") -> curve.
  std::map<std::string, Curve> curves;
};

// Serialises to the JSON layout above (pretty-printed).
std::string ToJson(const EvalResult& result);
// Parses the JSON layout; throws IoError naming `source` (a file name) on malformed content.
EvalResult ParseEvalResult(const std::string& json_text, const std::string& source);
// Reads / atomically writes (temporary file, then rename) a result file. Throw IoError.
EvalResult ReadEvalResult(const std::string& path);
void WriteEvalResult(const std::string& path, const EvalResult& result);

}  // namespace ness
