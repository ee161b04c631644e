// SPDX-License-Identifier: MIT
// Report rendering (ness/eval/report.hpp): tables with the best three per column, a ranking across
// datasets by each dataset's primary metric, and inline SVG line charts, in HTML and Markdown.
#include "ness/eval/report.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>

#include "ness/error.hpp"

#include "base/io/atomic_file.hpp"

namespace ness {
namespace {

std::string Esc(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// Text from result files (method, dataset, parameters) as literal Markdown: table separators,
// emphasis, code, links and HTML are backslash-escaped, line breaks become spaces (a '|' in a
// method name would otherwise split its table row).
std::string Md(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '\\':
      case '|':
      case '*':
      case '_':
      case '`':
      case '[':
      case ']':
      case '<':
      case '>':
      case '#':
      case '~':
        out += '\\';
        out += c;
        break;
      case '\n':
      case '\r':
        out += ' ';
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string Fmt(double v, int digits = 3) {
  if (!std::isfinite(v)) return "n/a";
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

struct Column {
  std::string title;
  bool higher_is_better = true;
  std::function<double(const EvalResult&)> get;
};

double Summary(const EvalResult& r, const std::string& key, const std::string& split) {
  auto it = r.summaries.find(key);
  if (it == r.summaries.end()) return std::nan("");
  auto jt = it->second.find(split);
  return jt == it->second.end() ? std::nan("") : jt->second;
}

double CurveAt(const EvalResult& r, const std::string& key, double threshold) {
  auto it = r.curves.find(key);
  if (it == r.curves.end() || !it->second.values.count("all")) return std::nan("");
  const auto& c = it->second;
  for (size_t i = 0; i < c.thresholds.size(); ++i)
    if (std::abs(c.thresholds[i] - threshold) < 1e-9) return c.values.at("all")[i];
  return std::nan("");
}

double Timing(const EvalResult& r, const std::string& key) {
  auto it = r.timing.find(key);
  return it == r.timing.end() ? std::nan("") : it->second;
}

std::vector<Column> ColumnsFor(const std::string& protocol) {
  std::vector<Column> cols;
  if (protocol == "homography") {
    cols.push_back(
        {"H-mAA all", true, [](const EvalResult& r) { return Summary(r, "h_maa", "all"); }});
    cols.push_back({"H-mAA illum.", true, [](const EvalResult& r) {
                      return Summary(r, "h_maa", "illumination");
                    }});
    cols.push_back({"H-mAA viewp.", true, [](const EvalResult& r) {
                      return Summary(r, "h_maa", "viewpoint");
                    }});
    cols.push_back({"MMA@3px", true, [](const EvalResult& r) { return CurveAt(r, "mma", 3); }});
    cols.push_back(
        {"Rep@3px", true, [](const EvalResult& r) { return CurveAt(r, "repeatability", 3); }});
    cols.push_back({"LE px", false, [](const EvalResult& r) {
                      return Summary(r, "localization_error", "all");
                    }});
  } else if (protocol == "sfm") {
    auto all = [](const char* key) {
      return [key](const EvalResult& r) { return Summary(r, key, "all"); };
    };
    cols.push_back({"registered", true, all("registered_fraction")});
    cols.push_back({"3D points", true, all("points3d")});
    cols.push_back({"track length", true, all("mean_track_length")});
    cols.push_back({"reproj. px median", false, all("reprojection_error_median")});
    cols.push_back({"reproj. px mean", false, all("reprojection_error_mean")});
    cols.push_back({"rot. deg median", false, all("rotation_error_median")});
    cols.push_back({"centre err. max (path)", false, all("centre_error_rel_max")});
    cols.push_back({"failures", false, [](const EvalResult& r) {
                      return static_cast<double>(r.num_failures);
                    }});
  } else {
    cols.push_back({"R-mAA", true, [](const EvalResult& r) { return Summary(r, "r_maa", "all"); }});
    cols.push_back({"t-mAA", true, [](const EvalResult& r) { return Summary(r, "t_maa", "all"); }});
    cols.push_back({"failures", false, [](const EvalResult& r) {
                      return static_cast<double>(r.num_failures);
                    }});
  }
  cols.push_back({"time s", false, [](const EvalResult& r) { return Timing(r, "total_s"); }});
  return cols;
}

// The primary metric ranking methods within a dataset.
double Primary(const EvalResult& r) {
  if (r.protocol == "homography") return Summary(r, "h_maa", "all");
  if (r.protocol == "sfm") return -Summary(r, "reprojection_error_median", "all");
  return (Summary(r, "r_maa", "all") + Summary(r, "t_maa", "all")) / 2;
}

// Rank (0, 1, 2, ...) of each value among finite ones; -1 for non-finite. Ties share a rank.
std::vector<int> Ranks(const std::vector<double>& v, bool higher) {
  std::vector<int> rank(v.size(), -1);
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) continue;
    int better = 0;
    for (double w : v)
      if (std::isfinite(w) && (higher ? w > v[i] : w < v[i])) ++better;
    rank[i] = better;
  }
  return rank;
}

const char* kColors[] = {"#1f77b4",
                         "#d62728",
                         "#2ca02c",
                         "#ff7f0e",
                         "#9467bd",
                         "#8c564b",
                         "#e377c2",
                         "#17becf",
                         "#7f7f7f",
                         "#bcbd22"};

std::string Svg(const std::string& title,
                const std::string& xlabel,
                const std::vector<std::pair<std::string, const Curve*>>& series) {
  const double W = 420, H = 270, L = 48, R = 140, T = 26, B = 40;
  double xmin = 1e300, xmax = -1e300;
  for (const auto& [name, c] : series)
    for (double t : c->thresholds) {
      xmin = std::min(xmin, t);
      xmax = std::max(xmax, t);
    }
  if (!(xmax > xmin)) xmax = xmin + 1;
  auto X = [&](double x) { return L + (x - xmin) / (xmax - xmin) * (W - L - R); };
  auto Y = [&](double y) { return T + (1 - y) * (H - T - B); };
  std::ostringstream s;
  s << std::fixed << std::setprecision(1);
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H
    << "\" viewBox=\"0 0 " << W << " " << H << "\" font-family=\"sans-serif\" font-size=\"11\">";
  s << "<text x=\"" << L << "\" y=\"16\" font-weight=\"bold\">" << Esc(title) << "</text>";
  for (int i = 0; i <= 5; ++i) {
    const double y = i / 5.0;
    s << "<line x1=\"" << L << "\" x2=\"" << W - R << "\" y1=\"" << Y(y) << "\" y2=\"" << Y(y)
      << "\" stroke=\"#ddd\"/><text x=\"" << L - 6 << "\" y=\"" << Y(y) + 4
      << "\" text-anchor=\"end\">" << Fmt(y, 1) << "</text>";
  }
  for (const auto& [name, c] : series) {
    (void)name;
    for (double t : c->thresholds)
      s << "<text x=\"" << X(t) << "\" y=\"" << H - B + 14 << "\" text-anchor=\"middle\">"
        << Fmt(t, t == std::floor(t) ? 0 : 1) << "</text>";
    break;
  }
  s << "<text x=\"" << (L + W - R) / 2 << "\" y=\"" << H - 8 << "\" text-anchor=\"middle\">"
    << Esc(xlabel) << "</text>";
  s << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << W - L - R << "\" height=\""
    << H - T - B << "\" fill=\"none\" stroke=\"#444\"/>";
  for (size_t k = 0; k < series.size(); ++k) {
    const Curve* c = series[k].second;
    const auto& v = c->values.at("all");
    const char* color = kColors[k % 10];
    s << "<polyline fill=\"none\" stroke=\"" << color << "\" stroke-width=\"2\" points=\"";
    for (size_t i = 0; i < v.size() && i < c->thresholds.size(); ++i)
      if (std::isfinite(v[i]))
        s << X(c->thresholds[i]) << "," << Y(std::clamp(v[i], 0.0, 1.0)) << " ";
    s << "\"/>";
    s << "<line x1=\"" << W - R + 8 << "\" x2=\"" << W - R + 24 << "\" y1=\"" << T + 8 + 15 * k
      << "\" y2=\"" << T + 8 + 15 * k << "\" stroke=\"" << color << "\" stroke-width=\"2\"/>";
    s << "<text x=\"" << W - R + 28 << "\" y=\"" << T + 12 + 15 * k << "\">" << Esc(series[k].first)
      << "</text>";
  }
  s << "</svg>";
  return s.str();
}

const std::vector<std::pair<std::string, std::string>> kCurves = {
    {"mma", "MMA"},
    {"repeatability", "Repeatability"},
    {"h_acc", "Homography accuracy"},
    {"r_acc", "Rotation accuracy"},
    {"t_acc", "Translation accuracy"}};

}  // namespace

Report MakeReport(const std::vector<EvalResult>& results, const std::string& title) {
  if (results.empty()) throw InvalidArgument("MakeReport: no results");
  // Datasets in first-seen order; within each, results in input order.
  std::vector<std::string> datasets;
  std::map<std::string, std::vector<const EvalResult*>> by_dataset;
  std::vector<std::string> methods;
  for (const auto& r : results) {
    if (!by_dataset.count(r.dataset)) datasets.push_back(r.dataset);
    by_dataset[r.dataset].push_back(&r);
    if (std::find(methods.begin(), methods.end(), r.method) == methods.end())
      methods.push_back(r.method);
  }
  std::ostringstream h, md;
  h << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>" << Esc(title)
    << "</title><style>body{font-family:sans-serif;margin:24px;max-width:1200px}"
       "table{border-collapse:collapse;margin:8px 0 20px}td,th{border:1px solid #bbb;padding:3px "
       "8px;text-align:right}th{background:#eee}td.m{text-align:left}"
       ".r0{background:#ffd54f;font-weight:bold}.r1{background:#e0e0e0;font-weight:bold}"
       ".r2{background:#f0c8a0;font-weight:bold}.charts{display:flex;flex-wrap:wrap;gap:8px}"
       "</style></head><body><h1>"
    << Esc(title) << "</h1>\n<p>Best three per column: <span class=\"r0\">first</span> "
    << "<span class=\"r1\">second</span> <span class=\"r2\">third</span>. mAA values in [0, 1]; "
       "LE = localisation error in px (lower is better); time = wall seconds of the whole "
       "run.</p>\n";
  md << "# " << Md(title)
     << "\n\nBest three per column in bold, rank in brackets. LE = localisation error in px "
        "(lower is better).\n\n";
  for (const auto& ds : datasets) {
    const auto& rs = by_dataset[ds];
    const std::string protocol = rs[0]->protocol;
    const auto cols = ColumnsFor(protocol);
    const char* unit = protocol == "sfm" ? " scenes" : " pairs";
    h << "<h2>" << Esc(ds) << " (" << Esc(protocol) << ", " << rs[0]->num_pairs << unit
      << ")</h2>\n<table><tr><th>method</th>";
    md << "## " << Md(ds) << " (" << Md(protocol) << ", " << rs[0]->num_pairs << unit
       << ")\n\n| method |";
    for (const auto& c : cols) {
      h << "<th>" << Esc(c.title) << "</th>";
      md << " " << c.title << " |";
    }
    h << "</tr>\n";
    md << "\n|---|";
    for (size_t i = 0; i < cols.size(); ++i) md << "---:|";
    md << "\n";
    std::vector<std::vector<int>> ranks;
    for (const auto& c : cols) {
      std::vector<double> v;
      for (const auto* r : rs) v.push_back(c.get(*r));
      ranks.push_back(Ranks(v, c.higher_is_better));
    }
    for (size_t m = 0; m < rs.size(); ++m) {
      h << "<tr><td class=\"m\">" << Esc(rs[m]->method) << "</td>";
      md << "| " << Md(rs[m]->method) << " |";
      for (size_t c = 0; c < cols.size(); ++c) {
        const double v = cols[c].get(*rs[m]);
        const int rk = ranks[c][m];
        const bool top = rk >= 0 && rk < 3 && rs.size() > 1;
        const int digits =
            cols[c].title == "failures" || cols[c].title == "3D points"
                ? 0
                : (cols[c].title == "time s" || cols[c].title == "track length" ? 1 : 3);
        h << "<td" << (top ? " class=\"r" + std::to_string(rk) + "\"" : "") << ">" << Fmt(v, digits)
          << "</td>";
        md << " "
           << (top ? "**" + Fmt(v, digits) + "** (" + std::to_string(rk + 1) + ")" : Fmt(v, digits))
           << " |";
      }
      h << "</tr>\n";
      md << "\n";
    }
    h << "</table>\n<div class=\"charts\">";
    for (const auto& [key, name] : kCurves) {
      std::vector<std::pair<std::string, const Curve*>> series;
      for (const auto* r : rs) {
        auto it = r->curves.find(key);
        if (it != r->curves.end() && it->second.values.count("all"))
          series.push_back({r->method, &it->second});
      }
      if (series.empty()) continue;
      const bool px = key == "mma" || key == "repeatability" || key == "h_acc";
      h << Svg(name + " (" + ds + ")", px ? "threshold, px" : "threshold, degrees", series);
    }
    h << "</div>\n";
    md << "\n";
  }
  // Ranking across datasets by each dataset's primary metric.
  h << "<h2>Ranking across datasets</h2>\n<p>Rank by H-mAA (homography) or (R-mAA + t-mAA)/2 "
       "(pose) within each dataset; mean over the datasets a method was evaluated on.</p>"
       "<table><tr><th>method</th>";
  md << "## Ranking across datasets\n\nRank by H-mAA (homography) or (R-mAA + t-mAA)/2 (pose).\n\n"
        "| method |";
  for (const auto& ds : datasets) {
    h << "<th>" << Esc(ds) << "</th>";
    md << " " << Md(ds) << " |";
  }
  h << "<th>mean rank</th></tr>\n";
  md << " mean rank |\n|---|";
  for (size_t i = 0; i <= datasets.size(); ++i) md << "---:|";
  md << "\n";
  std::map<std::string, std::map<std::string, int>> rank_of;
  for (const auto& ds : datasets) {
    std::vector<double> v;
    for (const auto* r : by_dataset[ds]) v.push_back(Primary(*r));
    const auto rk = Ranks(v, true);
    for (size_t i = 0; i < v.size(); ++i)
      if (rk[i] >= 0) rank_of[by_dataset[ds][i]->method][ds] = rk[i] + 1;
  }
  std::vector<std::pair<double, std::string>> order;
  for (const auto& m : methods) {
    double sum = 0;
    int n = 0;
    for (const auto& [ds, rk] : rank_of[m]) {
      (void)ds;
      sum += rk;
      ++n;
    }
    order.push_back({n ? sum / n : 1e9, m});
  }
  std::stable_sort(
      order.begin(), order.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [mean, m] : order) {
    h << "<tr><td class=\"m\">" << Esc(m) << "</td>";
    md << "| " << Md(m) << " |";
    for (const auto& ds : datasets) {
      const auto it = rank_of[m].find(ds);
      const std::string cell = it == rank_of[m].end() ? "-" : std::to_string(it->second);
      h << "<td>" << cell << "</td>";
      md << " " << cell << " |";
    }
    h << "<td>" << (mean < 1e9 ? Fmt(mean, 2) : "-") << "</td></tr>\n";
    md << " " << (mean < 1e9 ? Fmt(mean, 2) : "-") << " |\n";
  }
  h << "</table>\n<h2>Parameters, timing and versions</h2>\n";
  md << "\n## Parameters, timing and versions\n\n";
  for (const auto& r : results) {
    h << "<h3>" << Esc(r.method) << " on " << Esc(r.dataset) << "</h3><p>" << r.num_pairs
      << " pairs, " << r.num_failures
      << " failures.</p><table><tr><th>parameter</th><th>value</th></tr>";
    md << "### " << Md(r.method) << " on " << Md(r.dataset) << "\n\n"
       << r.num_pairs << " pairs, " << r.num_failures << " failures.\n\n";
    std::vector<std::pair<std::string, std::string>> rows;
    for (const auto& [k, v] : r.text_parameters) rows.push_back({k, v});
    for (const auto& [k, v] : r.numeric_parameters) {
      std::ostringstream s;
      s << v;
      rows.push_back({k, s.str()});
    }
    for (const auto& [k, v] : r.timing) rows.push_back({"timing: " + k, Fmt(v, 3)});
    for (const auto& [k, v] : r.versions) rows.push_back({"version: " + k, v});
    for (const auto& [key, splits] : r.summaries)
      for (const auto& [split, v] : splits) rows.push_back({key + "." + split, Fmt(v, 4)});
    md << "| parameter | value |\n|---|---|\n";
    for (const auto& [k, v] : rows) {
      h << "<tr><td class=\"m\">" << Esc(k) << "</td><td class=\"m\">" << Esc(v) << "</td></tr>";
      md << "| " << Md(k) << " | " << Md(v) << " |\n";
    }
    h << "</table>\n";
    md << "\n";
  }
  h << "</body></html>\n";
  return {h.str(), md.str()};
}

void WriteReport(const Report& report, const std::string& html_path) {
  const auto dir = std::filesystem::path(html_path).parent_path();
  io::WriteFileAtomic(html_path, report.html);
  io::WriteFileAtomic((dir / "report.md").string(), report.markdown);
}

}  // namespace ness
