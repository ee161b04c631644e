// SPDX-License-Identifier: MIT
// Throughput of the training batch scheduler (decode + crop + convert) on the real training
// photos of data_lists/training/train.txt (run scripts/fetch_photos.sh first; skipped with a
// message otherwise), for crop 256 / 560, batch 1 / 7, 1 / 2 workers: batches per second when the
// consumer never waits for anything else, and the consumer's total wait.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "ness/error.hpp"

#include "benchmarks/benchmark_util.hpp"
#include "libness/src/training/batch_scheduler.hpp"
#include "libness/src/training/image_list.hpp"

namespace {

std::vector<std::string> Photos() {
  const char* src = std::getenv("NESS_SOURCE_DIR");
  const std::string root = src ? src : NESS_SOURCE_DIR_DEFAULT;
  const std::string list = root + "/data_lists/training/train.txt";
  const std::string data = root + "/data/debian/root";
  if (!std::filesystem::exists(data)) return {};
  try {
    return ness::training::LoadImageList(list, data);
  } catch (const ness::Error& e) {  // e.g. only the opencv-doc part was fetched
    std::fprintf(stderr, "batch_scheduler_benchmark: %s\n", e.what());
    return {};
  }
}

void BM_BatchScheduler(benchmark::State& state) {
  static const auto photos = Photos();
  if (photos.empty()) {
    state.SkipWithError("training photos missing: run scripts/fetch_photos.sh (all packages)");
    return;
  }
  ness::training::BatchSchedulerOptions o;
  o.crop_size = static_cast<int>(state.range(0));
  o.batch_size = static_cast<int>(state.range(1));
  o.num_workers = static_cast<int>(state.range(2));
  o.seed = 1;
  ness::training::BatchScheduler s(photos, o);
  for (auto _ : state) benchmark::DoNotOptimize(s.Next().rgb.data());
  const auto st = s.stats();
  state.counters["batches_per_s"] =
      benchmark::Counter(static_cast<double>(st.batches), benchmark::Counter::kIsRate);
  state.counters["wait_s_per_batch"] = st.wait_seconds / std::max<long long>(1, st.batches);
  state.counters["build_s_per_batch"] = st.build_seconds / std::max<long long>(1, st.batches);
}
BENCHMARK(BM_BatchScheduler)
    ->ArgNames({"crop", "batch", "workers"})
    ->Apply([](benchmark::internal::Benchmark* b) {
      b->Args({256, 1, 1});
      for (int crop : {256, 560})
        for (int workers : {1, 2}) b->Args({crop, 7, workers});
      ness::bench::WallTimeMs(b);
    });

}  // namespace

BENCHMARK_MAIN();
