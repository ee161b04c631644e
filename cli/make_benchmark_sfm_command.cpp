// SPDX-License-Identifier: MIT
// `ness make-benchmark sfm`: multi-view scenes of textured boxes in a textured room with exact
// camera poses (images/ + a COLMAP text model per scene), deterministic by seed.
#include <cstdio>
#include <memory>

#include "ness/eval/sfm_benchmark.hpp"

#include "cli/commands.hpp"

namespace ness::cli {

void RegisterMakeBenchmarkSfmCommand(CLI::App& app) {
  auto o = std::make_shared<SfmBenchmarkOptions>();
  auto photos = std::make_shared<std::string>("data/photos");
  auto output = std::make_shared<std::string>();
  CLI::App* group =
      GetOrAddGroup(app, "make-benchmark", "Write synthetic benchmarks with exact ground truth");
  CLI::App* c = group->add_subcommand(
      "sfm", "Multi-view scenes (textured boxes in a room) with exact poses, COLMAP layout");
  c->add_option("--photos", *photos, "folder of photos for the textures (default data/photos)");
  c->add_option("--output", *output, "output folder (one sub-folder per scene)")->required();
  c->add_option(
      "--scenes", o->num_scenes, "number of scenes (default 3; paths orbit, track, zigzag)");
  c->add_option("--views", o->num_views, "cameras per scene (default 16)");
  c->add_option("--width", o->width, "image width (default 640)");
  c->add_option("--height", o->height, "image height (default 480)");
  c->add_option("--focal", o->focal_px, "focal length px (default 520)");
  c->add_option("--noise", o->noise_sigma, "sensor noise sigma, 8-bit levels (default 2)");
  c->add_option("--lighting", o->lighting, "per-view exposure change, relative (default 0.25)");
  c->add_option("--seed", o->seed, "random seed (default 1)");
  c->callback([o, photos, output] {
    const auto scenes = MakeSfmBenchmark(*photos, *output, *o);
    std::printf(
        "wrote %zu scenes of %d views to %s\n", scenes.size(), o->num_views, output->c_str());
  });
}

}  // namespace ness::cli
