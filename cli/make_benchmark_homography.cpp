// SPDX-License-Identifier: MIT
// `ness make-benchmark homography --photos DIR --output DIR [--seed S] [--sequences N]
// [--width W] [--height H] [--kinds alternate|both]`: synthetic HPatches-layout sequences.
#include <cstdio>
#include <memory>

#include "ness/eval/benchmark_maker.hpp"

#include "cli/commands.hpp"

namespace ness::cli {

void RegisterMakeBenchmarkHomographyCommand(CLI::App& app) {
  CLI::App* group =
      GetOrAddGroup(app, "make-benchmark", "Write synthetic benchmarks with exact ground truth");
  struct Args {
    std::string photos, output;
    HomographyBenchmarkOptions options;
  };
  auto a = std::make_shared<Args>();
  CLI::App* c = group->add_subcommand(
      "homography", "HPatches-layout viewpoint (v_) and illumination (i_) sequences from photos");
  c->add_option("--photos", a->photos, "folder of photos (*.jpg, *.png, *.ppm)")->required();
  c->add_option("--output", a->output, "output folder (HPatches layout + pairs.csv)")->required();
  c->add_option("--seed", a->options.seed, "random seed (default 0)");
  c->add_option("--sequences", a->options.num_sequences, "use the first N photos (0 = all)");
  c->add_option("--width", a->options.width, "image width, px (640)");
  c->add_option("--height", a->options.height, "image height, px (480)");
  c->add_option("--kinds",
                a->options.kinds,
                "alternate (photo k: v_ if k even, i_ if odd) or both (default alternate)");
  c->callback([a] {
    const auto s = MakeHomographyBenchmark(a->photos, a->output, a->options);
    std::printf("wrote %zu sequences, %d pairs to %s\n",
                s.sequences.size(),
                s.num_pairs,
                a->output.c_str());
  });
}

}  // namespace ness::cli
