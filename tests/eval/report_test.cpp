// SPDX-License-Identifier: MIT
// EvalResult JSON round trip and lenient reading (pose results as the pose protocol writes
// them), malformed files naming the file, and report generation (tables, best three, ranking,
// inline SVG, Markdown beside the HTML).
#include "ness/eval/report.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "ness/error.hpp"
#include "ness/eval/eval_result.hpp"

#include "tests/test_util.hpp"

namespace ness {
namespace {

EvalResult Homography(const std::string& method, double maa) {
  EvalResult r;
  r.method = method;
  r.dataset = "synth";
  r.protocol = "homography";
  r.num_pairs = 40;
  r.num_failures = 1;
  r.summaries["h_maa"] = {{"all", maa}, {"illumination", maa - 0.1}, {"viewpoint", maa + 0.1}};
  r.summaries["localization_error"] = {{"all", 1.0 + maa}};  // px: lower is better
  r.curves["h_acc"].thresholds = {1, 2, 3, 4, 5};
  r.curves["h_acc"].values["all"] = {maa / 2, maa, maa, maa, 1};
  r.curves["mma"].thresholds = {1, 2, 3};
  r.curves["mma"].values["all"] = {0.2, 0.5, maa};
  r.timing["total_s"] = 12.5;
  r.text_parameters["detector"] = method;
  r.numeric_parameters["lowe_ratio"] = 0.99;
  r.versions["opencv"] = "4.6.0";
  return r;
}

TEST(EvalResult, JsonRoundTrip) {
  EvalResult r = Homography("a<b>", 0.5);
  r.curves["h_acc"].values["all"][0] = std::numeric_limits<double>::quiet_NaN();
  const EvalResult back = ParseEvalResult(ToJson(r), "mem");
  EXPECT_EQ(back.method, "a<b>");
  EXPECT_EQ(back.num_pairs, 40);
  EXPECT_EQ(back.num_failures, 1);
  EXPECT_EQ(back.summaries, r.summaries);
  EXPECT_EQ(back.curves.at("mma").values, r.curves.at("mma").values);
  EXPECT_TRUE(std::isnan(back.curves.at("h_acc").values.at("all")[0]));
  EXPECT_EQ(back.text_parameters.at("detector"), "a<b>");
  EXPECT_EQ(back.numeric_parameters.at("lowe_ratio"), 0.99);
}

TEST(EvalResult, ReadsPoseResultsWithBareNumbersAndArrays) {
  const std::string pose = R"({"method": "sift+rootsift", "dataset": "imcpt-test",
    "num_pairs": 10, "num_failures": 2, "parameters": {"estimator": "fundamental", "ratio": 0.99},
    "timing": {"total_s": 3}, "r_maa": 0.61, "t_maa": 0.42,
    "r_acc": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
    "t_acc": {"thresholds": [1, 2], "all": [0.3, 0.5]}})";
  const EvalResult r = ParseEvalResult(pose, "p.json");
  EXPECT_EQ(r.protocol, "pose");
  EXPECT_DOUBLE_EQ(r.summaries.at("r_maa").at("all"), 0.61);
  EXPECT_EQ(r.curves.at("r_acc").thresholds.size(), 10u);
  EXPECT_DOUBLE_EQ(r.curves.at("r_acc").thresholds[9], 10.0);
  EXPECT_EQ(r.curves.at("t_acc").values.at("all").size(), 2u);
  EXPECT_EQ(r.text_parameters.at("estimator"), "fundamental");
}

TEST(EvalResult, MalformedFilesNameTheFile) {
  const auto dir = test::ScratchDir();
  const std::string f = (dir / "bad.json").string();
  std::ofstream(f) << "{\"method\": 1}";
  try {
    ReadEvalResult(f);
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(f), std::string::npos);
  }
  std::ofstream(f) << "{not json";
  EXPECT_THROW(ReadEvalResult(f), IoError);
  std::ofstream(f) << R"({"method":"m","dataset":"d","num_pairs":1,
                        "mma":{"thresholds":[1,2],"all":[0.5]}})";
  try {
    ReadEvalResult(f);
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("mma.all"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadEvalResult((dir / "missing.json").string()), IoError);
}

TEST(EvalResult, CountsOutOfRangeAreRefused) {
  const auto dir = test::ScratchDir();
  const std::string f = (dir / "r.json").string();
  auto error = [&](const std::string& counts) -> std::string {
    std::ofstream(f) << R"({"method":"m","dataset":"d",)" << counts << "}";
    try {
      ReadEvalResult(f);
    } catch (const IoError& e) {
      return e.what();
    }
    return "";
  };
  // 1e300 failures became -2147483648 in the report.
  EXPECT_NE(error(R"("num_pairs":10,"num_failures":1e300)")
                .find(f + ": 'num_failures' = 1e+300 "
                          "is not a whole number in [0, 10]"),
            std::string::npos)
      << error(R"("num_pairs":10,"num_failures":1e300)");
  EXPECT_NE(error(R"("num_pairs":10,"num_failures":-1)").find("'num_failures'"), std::string::npos);
  EXPECT_NE(error(R"("num_pairs":10,"num_failures":2.5)").find("'num_failures'"),
            std::string::npos);
  EXPECT_NE(error(R"("num_pairs":10,"num_failures":11)").find("'num_failures'"), std::string::npos);
  EXPECT_NE(error(R"("num_pairs":10000000000000)").find("'num_pairs'"), std::string::npos);
  EXPECT_NE(error(R"("num_pairs":-3)").find("'num_pairs'"), std::string::npos);
  EXPECT_EQ(error(R"("num_pairs":10,"num_failures":3.0)"), "");  // pose results write floats
}

TEST(Report, MarkdownEscapesNames) {
  EvalResult r = Homography("a|b *bold* _it_ `code` [l](u) <i>", 0.5);
  r.dataset = "set|x";
  r.text_parameters["note"] = "p|q\nnext line";
  const Report rep = MakeReport({r, Homography("plain", 0.4)}, "T|*");
  const std::string& md = rep.markdown;
  EXPECT_NE(md.find("| a\\|b \\*bold\\* \\_it\\_ \\`code\\` \\[l\\](u) \\<i\\> |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("## set\\|x (homography"), std::string::npos) << md;
  EXPECT_NE(md.find("# T\\|\\*"), std::string::npos) << md;
  EXPECT_NE(md.find("| note | p\\|q next line |"), std::string::npos) << md;
  // Every table row has as many unescaped '|' as its header.
  size_t rows = 0;
  std::istringstream lines(md);
  std::string line, header;
  while (std::getline(lines, line)) {
    if (line.rfind("| method |", 0) == 0) header = line;
    if (line.rfind("| a", 0) != 0 || header.empty()) continue;
    auto bars = [](const std::string& l) {
      size_t n = 0;
      for (size_t i = 0; i < l.size(); ++i) n += l[i] == '|' && (i == 0 || l[i - 1] != '\\');
      return n;
    };
    EXPECT_EQ(bars(line), bars(header)) << line;
    ++rows;
  }
  EXPECT_GE(rows, 2u);
}

TEST(Report, TablesBestThreeRankingAndCurves) {
  std::vector<EvalResult> rs = {Homography("m1", 0.40),
                                Homography("m2", 0.70),
                                Homography("m3", 0.55),
                                Homography("m4", 0.10)};
  EvalResult pose;
  pose.method = "m2";
  pose.dataset = "pose-synth";
  pose.protocol = "pose";
  pose.num_pairs = 5;
  pose.summaries["r_maa"]["all"] = 0.3;
  pose.summaries["t_maa"]["all"] = 0.2;
  pose.curves["r_acc"].thresholds = {1, 2};
  pose.curves["r_acc"].values["all"] = {0.1, 0.5};
  rs.push_back(pose);
  const Report rep = MakeReport(rs, "T");
  // Best of H-mAA all is m2 (0.700), second m3, third m1; m4 unmarked.
  EXPECT_NE(rep.html.find("<td class=\"r0\">0.700</td>"), std::string::npos);
  EXPECT_NE(rep.html.find("<td class=\"r1\">0.550</td>"), std::string::npos);
  EXPECT_NE(rep.html.find("<td class=\"r2\">0.400</td>"), std::string::npos);
  EXPECT_NE(rep.html.find("<td>0.100</td>"), std::string::npos);
  // Localisation error: lower is better, so m4 (1.100 px) first, then m1, m3; m2 unmarked.
  EXPECT_NE(rep.html.find("<th>LE px</th>"), std::string::npos);
  EXPECT_NE(rep.html.find("<td class=\"r0\">1.100</td>"), std::string::npos);
  EXPECT_NE(rep.html.find("<td class=\"r1\">1.400</td>"), std::string::npos);
  EXPECT_NE(rep.html.find("<td class=\"r2\">1.550</td>"), std::string::npos);
  EXPECT_NE(rep.html.find("<td>1.700</td>"), std::string::npos);
  EXPECT_NE(rep.markdown.find(" LE px |"), std::string::npos) << rep.markdown;
  EXPECT_NE(rep.markdown.find(" **1.100** (1) |"), std::string::npos) << rep.markdown;
  EXPECT_NE(rep.html.find("<svg"), std::string::npos);
  EXPECT_NE(rep.html.find("Rotation accuracy"), std::string::npos);
  EXPECT_EQ(rep.html.find("<script"), std::string::npos);  // self-contained, static
  EXPECT_EQ(rep.html.find("<link"), std::string::npos);    // no external resources
  EXPECT_EQ(rep.html.find("src="), std::string::npos);
  EXPECT_NE(rep.markdown.find("| m2 | **0.700** (1) |"), std::string::npos) << rep.markdown;
  EXPECT_NE(rep.markdown.find("## Ranking across datasets"), std::string::npos);
  // m2 ranks 1 on both datasets: first row of the ranking with mean rank 1.00.
  const auto rank_pos = rep.markdown.find("## Ranking across datasets");
  const auto m2_row = rep.markdown.find("| m2 | 1 | 1 | 1.00 |", rank_pos);
  EXPECT_NE(m2_row, std::string::npos) << rep.markdown.substr(rank_pos);
  EXPECT_THROW(MakeReport({}), InvalidArgument);
  const auto dir = test::ScratchDir();
  WriteReport(rep, (dir / "r.html").string());
  EXPECT_TRUE(std::filesystem::exists(dir / "r.html"));
  EXPECT_TRUE(std::filesystem::exists(dir / "report.md"));
}

TEST(Report, SfmTableRanksReprojectionErrorLowestFirst) {
  std::vector<EvalResult> rs;
  for (const auto& [method, err] :
       std::vector<std::pair<std::string, double>>{{"a", 0.9}, {"b", 0.2}, {"c", 0.5}}) {
    EvalResult r;
    r.method = method;
    r.dataset = "rooms";
    r.protocol = "sfm";
    r.num_pairs = 3;
    r.summaries["registered_fraction"]["all"] = 1.0;
    r.summaries["points3d"]["all"] = 1500;
    r.summaries["reprojection_error_median"]["all"] = err;
    r.summaries["reprojection_error_median"]["scene_000"] = err;
    rs.push_back(r);
  }
  const Report rep = MakeReport(rs, "T");
  EXPECT_NE(rep.markdown.find("## rooms (sfm, 3 scenes)"), std::string::npos) << rep.markdown;
  EXPECT_NE(rep.markdown.find("reproj. px median"), std::string::npos);
  // Lower is better: b first, c second, a third.
  EXPECT_NE(rep.html.find("<td class=\"r0\">0.200</td>"), std::string::npos) << rep.html;
  EXPECT_NE(rep.html.find("<td class=\"r2\">0.900</td>"), std::string::npos);
  // The JSON of an sfm result round-trips with its per-scene splits.
  const EvalResult back = ParseEvalResult(ToJson(rs[1]), "x.json");
  EXPECT_EQ(back.protocol, "sfm");
  EXPECT_DOUBLE_EQ(back.summaries.at("reprojection_error_median").at("scene_000"), 0.2);
}

}  // namespace
}  // namespace ness
