// SPDX-License-Identifier: MIT
// `ness make-benchmark pose`: writes a pairs-text pose benchmark with exact ground truth from a
// folder of photos (piecewise-planar scenes seen by two known cameras), deterministic by seed.
#include <cstdio>
#include <memory>

#include "ness/eval/pose_benchmark.hpp"

#include "cli/commands.hpp"

namespace ness::cli {
namespace {

struct Args {
  std::string photos = "data/debian", output;
  PoseBenchmarkOptions options;
};

}  // namespace

void RegisterMakeBenchmarkPoseCommand(CLI::App& app) {
  auto a = std::make_shared<Args>();
  CLI::App* group =
      GetOrAddGroup(app, "make-benchmark", "Write synthetic benchmarks with exact ground truth");
  CLI::App* c =
      group->add_subcommand("pose", "Two-view piecewise-planar scenes textured with photos");
  c->add_option(
      "--photos", a->photos, "folder of photos, searched recursively (default data/debian)");
  c->add_option("--output", a->output, "output folder (images/ and pairs.txt)")->required();
  c->add_option("--num-pairs", a->options.num_pairs, "number of pairs (default 40)");
  c->add_option("--width", a->options.width, "image width (default 640)");
  c->add_option("--height", a->options.height, "image height (default 480)");
  c->add_option("--focal", a->options.focal_px, "focal length px (default 520)");
  c->add_option("--min-rotation", a->options.min_rotation_deg, "degrees (default 4)");
  c->add_option("--max-rotation", a->options.max_rotation_deg, "degrees (default 20)");
  c->add_option("--noise", a->options.noise_sigma, "pixel noise sigma, 8-bit levels (default 2)");
  c->add_option("--seed", a->options.seed, "random seed (default 1)");
  c->callback([a] {
    const int n = MakePoseBenchmark(a->photos, a->output, a->options);
    std::printf("wrote %d pairs to %s/pairs.txt\n", n, a->output.c_str());
  });
}

}  // namespace ness::cli
