// SPDX-License-Identifier: MIT
// JSON serialisation of ness::EvalResult (nlohmann::json), atomic file writes and the accuracy
// curve shared by the homography and pose protocols.
#include "ness/eval/eval_result.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <system_error>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"
#include "libness/src/eval/accuracy.hpp"

namespace ness {
namespace {

using nlohmann::json;

const char* kReserved[] = {"method",
                           "dataset",
                           "protocol",
                           "num_pairs",
                           "num_failures",
                           "parameters",
                           "timing",
                           "versions"};

bool IsReserved(const std::string& key) {
  for (const char* r : kReserved)
    if (key == r) return true;
  return false;
}

// JSON has no infinity: non-finite numbers are written as null.
json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

double ReadNumber(const json& j, const std::string& what, const std::string& source) {
  if (j.is_null()) return std::nan("");
  if (!j.is_number()) throw IoError(source + ": '" + what + "' must be a number");
  return j.get<double>();
}

std::vector<double> ReadArray(const json& j, const std::string& what, const std::string& source) {
  if (!j.is_array()) throw IoError(source + ": '" + what + "' must be an array of numbers");
  std::vector<double> out;
  for (const auto& v : j) out.push_back(ReadNumber(v, what, source));
  return out;
}

}  // namespace

std::string ToJson(const EvalResult& r) {
  json j;
  j["method"] = r.method;
  j["dataset"] = r.dataset;
  j["protocol"] = r.protocol;
  j["num_pairs"] = r.num_pairs;
  j["num_failures"] = r.num_failures;
  json params = json::object();
  for (const auto& [k, v] : r.numeric_parameters) params[k] = Number(v);
  for (const auto& [k, v] : r.text_parameters) params[k] = v;
  j["parameters"] = params;
  json timing = json::object();
  for (const auto& [k, v] : r.timing) timing[k] = Number(v);
  j["timing"] = timing;
  j["versions"] = json(r.versions);
  for (const auto& [key, splits] : r.summaries) {
    json s = json::object();
    for (const auto& [split, v] : splits) s[split] = Number(v);
    j[key] = s;
  }
  for (const auto& [key, curve] : r.curves) {
    json c = json::object();
    json t = json::array();
    for (double v : curve.thresholds) t.push_back(Number(v));
    c["thresholds"] = t;
    for (const auto& [split, values] : curve.values) {
      json a = json::array();
      for (double v : values) a.push_back(Number(v));
      c[split] = a;
    }
    j[key] = c;
  }
  return j.dump(2) + "\n";
}

EvalResult ParseEvalResult(const std::string& text, const std::string& source) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    // parse_error, and out_of_range for a number beyond double ("1E400").
    throw IoError(source + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw IoError(source + ": a result file must hold a JSON object");
  EvalResult r;
  auto str = [&](const char* key, bool required) -> std::string {
    if (!j.contains(key)) {
      if (required) throw IoError(source + ": missing key '" + key + "'");
      return "";
    }
    if (!j[key].is_string()) throw IoError(source + ": '" + key + "' must be a string");
    return j[key].get<std::string>();
  };
  r.method = str("method", true);
  r.dataset = str("dataset", true);
  r.protocol = str("protocol", false);
  // Counts are whole numbers in range (1e300 failures would wrap around in an int).
  auto count = [&](const std::string& key, double hi) {
    const double v = j[key].get<double>();
    if (!(v >= 0 && v <= hi && v == std::floor(v))) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%g", v);
      throw IoError(source + ": '" + key + "' = " + buf + " is not a whole number in [0, " +
                    std::to_string(static_cast<long long>(hi)) + "]");
    }
    return static_cast<int>(v);
  };
  if (!j.contains("num_pairs") || !j["num_pairs"].is_number())
    throw IoError(source + ": missing or non-numeric 'num_pairs'");
  r.num_pairs = count("num_pairs", std::numeric_limits<int>::max());
  if (j.contains("num_failures")) {
    if (!j["num_failures"].is_number()) throw IoError(source + ": 'num_failures' must be a number");
    r.num_failures = count("num_failures", r.num_pairs);
  }
  if (j.contains("parameters")) {
    if (!j["parameters"].is_object()) throw IoError(source + ": 'parameters' must be an object");
    for (const auto& [k, v] : j["parameters"].items()) {
      if (v.is_number()) {
        r.numeric_parameters[k] = v.get<double>();
      } else if (v.is_string()) {
        r.text_parameters[k] = v.get<std::string>();
      } else {
        r.text_parameters[k] = v.dump();
      }
    }
  }
  if (j.contains("timing")) {
    if (!j["timing"].is_object()) throw IoError(source + ": 'timing' must be an object");
    for (const auto& [k, v] : j["timing"].items())
      r.timing[k] = ReadNumber(v, "timing." + k, source);
  }
  if (j.contains("versions") && j["versions"].is_object()) {
    for (const auto& [k, v] : j["versions"].items())
      r.versions[k] = v.is_string() ? v.get<std::string>() : v.dump();
  }
  if (r.protocol.empty()) r.protocol = j.contains("h_maa") ? "homography" : "pose";
  for (const auto& [key, v] : j.items()) {
    if (IsReserved(key)) continue;
    if (v.is_number() || v.is_null()) {
      r.summaries[key]["all"] = ReadNumber(v, key, source);
    } else if (v.is_array()) {
      Curve c;
      c.values["all"] = ReadArray(v, key, source);
      for (size_t i = 0; i < c.values["all"].size(); ++i) c.thresholds.push_back(i + 1.0);
      r.curves[key] = c;
    } else if (v.is_object() && v.contains("thresholds")) {
      Curve c;
      c.thresholds = ReadArray(v["thresholds"], key + ".thresholds", source);
      for (const auto& [split, a] : v.items()) {
        if (split == "thresholds") continue;
        c.values[split] = ReadArray(a, key + "." + split, source);
        if (c.values[split].size() != c.thresholds.size())
          throw IoError(source + ": '" + key + "." + split + "' has " +
                        std::to_string(c.values[split].size()) + " values for " +
                        std::to_string(c.thresholds.size()) + " thresholds");
      }
      r.curves[key] = c;
    } else if (v.is_object()) {
      bool numeric = !v.empty();
      for (const auto& [split, x] : v.items()) numeric = numeric && (x.is_number() || x.is_null());
      if (!numeric) continue;  // other objects (extra information) are ignored
      for (const auto& [split, x] : v.items()) r.summaries[key][split] = ReadNumber(x, key, source);
    }
  }
  return r;
}

EvalResult ReadEvalResult(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open result file");
  std::stringstream buf;
  buf << in.rdbuf();
  return ParseEvalResult(buf.str(), path);
}

void WriteEvalResult(const std::string& path, const EvalResult& result) {
  io::WriteFileAtomic(path, ToJson(result));
}

std::vector<double> AccuracyCurve(const std::vector<double>& errors,
                                  const std::vector<double>& thresholds) {
  std::vector<double> acc(thresholds.size(), 0.0);
  if (errors.empty()) return acc;
  for (size_t t = 0; t < thresholds.size(); ++t) {
    size_t n = 0;
    for (double e : errors) n += (std::isfinite(e) && e <= thresholds[t]) ? 1 : 0;
    acc[t] = static_cast<double>(n) / errors.size();
  }
  return acc;
}

double MeanOf(const std::vector<double>& values) {
  if (values.empty()) return 0;
  double s = 0;
  for (double v : values) s += v;
  return s / values.size();
}

}  // namespace ness
