// SPDX-License-Identifier: MIT
// The one CSV line reader of ness (pair lists, calibration lists): fields separated by commas,
// a field in double quotes may hold commas (the quotes are dropped), '\r' is ignored and blanks
// around a field are trimmed. An empty line gives one empty field.
#pragma once

#include <string>
#include <vector>

namespace ness::util {

std::vector<std::string> SplitCsvLine(const std::string& line);

}  // namespace ness::util
