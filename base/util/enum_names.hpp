// SPDX-License-Identifier: MIT
// Names of enum values from one table: the value's name, the value of a name and the list of
// valid names for error messages, so that ToString / Parse* pairs cannot drift apart.
#pragma once

#include <optional>
#include <string>
#include <utility>

namespace ness::util {

template <typename Enum>
using EnumName = std::pair<Enum, const char*>;

// The name of `value` in `table`, `fallback` when it is not listed.
template <typename Enum, size_t N>
std::string NameOf(const EnumName<Enum> (&table)[N], Enum value, const char* fallback) {
  for (const auto& [v, name] : table) {
    if (v == value) return name;
  }
  return fallback;
}

// The value named `name` in `table`; nullopt when none is.
template <typename Enum, size_t N>
std::optional<Enum> ValueNamed(const EnumName<Enum> (&table)[N], const std::string& name) {
  for (const auto& [v, n] : table) {
    if (name == n) return v;
  }
  return std::nullopt;
}

// "a, b, c": the names of `table` in order.
template <typename Enum, size_t N>
std::string NameList(const EnumName<Enum> (&table)[N]) {
  std::string out;
  for (const auto& entry : table) out += (out.empty() ? "" : ", ") + std::string(entry.second);
  return out;
}

}  // namespace ness::util
