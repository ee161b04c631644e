// SPDX-License-Identifier: MIT
// Settings records of outputs and their comparison (see output_settings.hpp).
#include "libness/src/io/output_settings.hpp"

#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "libness/src/io/bounded_read.hpp"

namespace ness::io {

std::string CompareSettings(const std::string& output,
                            const std::vector<std::string>& keys,
                            const std::map<std::string, std::optional<std::string>>& recorded,
                            const Settings& run,
                            bool complete_record) {
  std::vector<std::string> changed, missing;  // values that differ; keys on one side only
  for (const auto& key : std::set<std::string>(keys.begin(), keys.end())) {
    const auto r = recorded.find(key);
    const std::optional<std::string> old = r == recorded.end() ? std::nullopt : r->second;
    const auto now = run.find(key);
    if (now != run.end() && old) {
      if (*old != now->second) {
        changed.push_back("was made with " + key + " = " + *old + ", this run has " + key + " = " +
                          now->second);
      }
    } else if (old) {
      missing.push_back("was made with " + key + " = " + *old + ", this run has no " + key);
    } else if (now != run.end()) {
      missing.push_back((complete_record
                             ? "was made without " + key
                             : "does not record " + key + " (made by an older ness extract?)") +
                        ", this run has " + key + " = " + now->second);
    }
  }
  if (changed.empty() && missing.empty()) return "";
  std::string differences;
  for (const auto* list : {&changed, &missing}) {
    for (const auto& d : *list) differences += (differences.empty() ? "" : "; ") + d;
  }
  return output + " " + differences +
         "; resume only with the same settings (or choose another output)";
}

std::string JoinKeys(const Settings& settings) {
  std::string out;
  for (const auto& [key, value] : settings) {
    (void)value;
    out += (out.empty() ? "" : ",") + key;
  }
  return out;
}

std::vector<std::string> SplitKeys(const std::string& joined) {
  std::vector<std::string> keys;
  std::stringstream in(joined);
  std::string key;
  while (std::getline(in, key, ',')) {
    if (!key.empty()) keys.push_back(key);
  }
  return keys;
}

std::string SettingsFilePath(const std::string& folder) {
  return (std::filesystem::path(folder) / "ness_settings.json").string();
}

std::optional<Settings> ReadSettingsFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  const std::vector<uint8_t> bytes = ReadRegularFile(path, 1 << 20, "the settings-file limit");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(bytes.begin(), bytes.end());
  } catch (const std::exception& e) {
    throw IoError(path + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object() || !j.contains("ness_settings") || !j["ness_settings"].is_object()) {
    throw IoError(path + ": no \"ness_settings\" object");
  }
  Settings settings;
  for (const auto& [key, value] : j["ness_settings"].items()) {
    if (!value.is_string()) throw IoError(path + ": setting '" + key + "' is not a string");
    settings[key] = value.get<std::string>();
  }
  return settings;
}

void WriteSettingsFile(const std::string& path, const Settings& settings) {
  nlohmann::json j;
  j["ness_settings"] = settings;
  j["about"] =
      "the settings of `ness extract` that made the feature files in this folder; "
      "`--resume` refuses other settings";
  WriteFileAtomic(path, j.dump(2) + "\n");
}

}  // namespace ness::io
