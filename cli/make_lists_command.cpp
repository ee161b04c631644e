// SPDX-License-Identifier: MIT
// `ness make-lists DATASET --root DIR --output LIST.csv`: regenerates the IMC-PT / MegaDepth /
// ScanNet pair lists from a copy of the dataset with the documented rules and a fixed seed
// (ness/eval/make_lists.hpp); prints the pairs per scene.
#include <cstdio>
#include <memory>
#include <sstream>

#include "ness/error.hpp"
#include "ness/eval/make_lists.hpp"

#include "cli/commands.hpp"

namespace ness::cli {
namespace {

struct MakeListsArgs {
  MakeListsOptions options;
  std::string output, scenes;
};

void RunMakeLists(const MakeListsArgs& a) {
  MakeListsOptions o = a.options;
  std::stringstream s(a.scenes);
  for (std::string scene; std::getline(s, scene, ',');) {
    if (!scene.empty()) o.scenes.push_back(scene);
  }
  const PairList list = MakePairList(o);
  WritePairListCsv(a.output, list);
  for (const auto& [scene, n] : list.pairs_per_scene) {
    std::fprintf(stderr, "  %s: %d pairs\n", scene.c_str(), n);
  }
  std::printf("%s %s: %zu pairs in %zu scenes -> %s (%d calibration files written under %s)\n",
              o.dataset.c_str(),
              o.split.c_str(),
              list.rows.size(),
              list.pairs_per_scene.size(),
              a.output.c_str(),
              list.calibration_files_written,
              o.root.c_str());
}

}  // namespace

void RegisterMakeListsCommand(CLI::App& app) {
  auto a = std::make_shared<MakeListsArgs>();
  CLI::App* c = app.add_subcommand(
      "make-lists", "Regenerate IMC-PT / MegaDepth / ScanNet pose pair lists from the dataset");
  c->add_option("dataset", a->options.dataset, "imcpt, megadepth or scannet")->required();
  c->add_option("--root", a->options.root, "the dataset copy (list paths are relative to it)")
      ->required();
  c->add_option("--output", a->output, "CSV pair list to write (for `ness eval pose --root`)")
      ->required();
  c->add_option("--split", a->options.split, "test or val (default test)");
  c->add_option("--scenes", a->scenes, "comma-separated scenes (default: the split's scenes)");
  c->add_option("--seed", a->options.seed, "sampling seed (default 0)");
  c->add_option("--samples",
                a->options.samples,
                "MegaDepth pairs per scene (200) / ScanNet frames per interval (74 test, 9 val)");
  c->add_option("--min-visibility", a->options.min_visibility, "IMC-PT test (default 0.1)");
  c->add_option("--min-overlap", a->options.min_overlap, "MegaDepth (default 0.5)");
  c->add_option("--max-overlap", a->options.max_overlap, "MegaDepth (default 1.0)");
  c->add_option("--intervals", a->options.intervals, "ScanNet frame gaps (default 10 30 60)");
  c->callback([a] { RunMakeLists(*a); });
}

}  // namespace ness::cli
