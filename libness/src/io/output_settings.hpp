// SPDX-License-Identifier: MIT
// The settings an output was made with (FeatureWriterOptions::attributes: detector, k,
// thresholds, sub-pixel step, descriptor, stability, model sha256, ...) and their comparison
// when a run adds to an existing output. Internal to libness.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ness::io {

using Settings = std::map<std::string, std::string>;

// "" when `recorded` (what the output holds; nullopt for a key it lacks) matches `run` on every
// key of `keys`; else one message naming every differing setting, values that differ first,
// e.g. "<output> was made with detector = shi-tomasi, this run has detector = harris; resume
// only with ...". complete_record: the output lists all its settings (a key it lacks was not
// set); otherwise it was made by an older ness extract, which recorded fewer.
std::string CompareSettings(const std::string& output,
                            const std::vector<std::string>& keys,
                            const std::map<std::string, std::optional<std::string>>& recorded,
                            const Settings& run,
                            bool complete_record);

// The keys joined by ',' (recorded as the `ness_settings` attribute, so that a later run also
// sees the settings it does not set itself) and back.
std::string JoinKeys(const Settings& settings);
std::vector<std::string> SplitKeys(const std::string& joined);

// The settings file of the per-image formats ("<folder>/ness_settings.json"): a JSON object of
// strings. Read: nullopt when absent; throws IoError when malformed. Write: atomically.
std::string SettingsFilePath(const std::string& folder);
std::optional<Settings> ReadSettingsFile(const std::string& path);
void WriteSettingsFile(const std::string& path, const Settings& settings);

}  // namespace ness::io
