// SPDX-License-Identifier: MIT
// `ness report`: evaluation results (ness::EvalResult, one per method and dataset) turned into one
// self-contained HTML page (inline CSS and SVG curves; opens offline) and a Markdown summary:
// per-dataset tables like the paper's with the best three of each column marked, the ranking
// across datasets, accuracy-threshold curves, parameters, versions and timing.
#pragma once

#include <string>
#include <vector>

#include "ness/eval/eval_result.hpp"

namespace ness {

struct Report {
  std::string html;
  std::string markdown;
};

// results: any mix of homography and pose results; at least one. Throws InvalidArgument when
// empty.
Report MakeReport(const std::vector<EvalResult>& results,
                  const std::string& title = "ness evaluation");

// Writes html_path and report.md in the same folder (atomically). Throws IoError.
void WriteReport(const Report& report, const std::string& html_path);

}  // namespace ness
