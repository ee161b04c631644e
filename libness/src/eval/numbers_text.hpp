// SPDX-License-Identifier: MIT
// Reading a text file of whitespace-separated numbers (HPatches homographies, ScanNet
// matrices) with errors that name the file and line. Internal to ness_eval.
#pragma once

#include <cmath>
#include <cstdlib>
#include <istream>
#include <sstream>
#include <string>
#include <vector>

#include "ness/error.hpp"

namespace ness::eval_internal {

// Every number of `in`, in order. Throws IoError "<path>:<line>: '<token>' is not a number" for
// a token that is no number (with `finite_only`, no finite number).
inline std::vector<double> ReadNumbersText(std::istream& in,
                                           const std::string& path,
                                           bool finite_only) {
  std::vector<double> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream s(line);
    std::string tok;
    while (s >> tok) {
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (end == tok.c_str() || *end != '\0' || (finite_only && !std::isfinite(v))) {
        throw IoError(path + ":" + std::to_string(line_no) + ": '" + tok + "' is not a number");
      }
      out.push_back(v);
    }
  }
  return out;
}

}  // namespace ness::eval_internal
