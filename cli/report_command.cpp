// SPDX-License-Identifier: MIT
// `ness report RESULT.json... --output report.html`: one self-contained HTML page plus
// report.md beside it.
#include <cstdio>
#include <memory>

#include "ness/eval/report.hpp"

#include "cli/commands.hpp"

namespace ness::cli {

void RegisterReportCommand(CLI::App& app) {
  struct Args {
    std::vector<std::string> inputs;
    std::string output, title = "ness evaluation";
  };
  auto a = std::make_shared<Args>();
  CLI::App* c = app.add_subcommand("report", "Turn evaluation results into HTML + Markdown");
  c->add_option("results", a->inputs, "result JSON files (ness eval --output)")->required();
  c->add_option("--output", a->output, "HTML file; report.md is written beside it")->required();
  c->add_option("--title", a->title, "page title");
  c->callback([a] {
    std::vector<EvalResult> results;
    for (const auto& f : a->inputs) results.push_back(ReadEvalResult(f));
    WriteReport(MakeReport(results, a->title), a->output);
    std::printf("report of %zu results -> %s (+ report.md)\n", results.size(), a->output.c_str());
  });
}

}  // namespace ness::cli
