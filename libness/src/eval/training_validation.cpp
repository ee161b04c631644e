// SPDX-License-Identifier: MIT
// MakeHomographyValidation: the benchmark maker and the homography protocol behind the
// validation of ness::Train (see ness/eval/training_validation.hpp).
#include "ness/eval/training_validation.hpp"

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "ness/eval/benchmark_maker.hpp"
#include "ness/eval/homography_eval.hpp"
#include "ness/eval/hpatches.hpp"

namespace ness {

HomographyValidation MakeHomographyValidation(const TrainingOptions& options) {
  HomographyValidation v;
  v.make_benchmark = [options](const std::string& photos_dir, const std::string& bench_dir) {
    HomographyBenchmarkOptions bo;
    bo.width = options.val_image_width;
    bo.height = options.val_image_height;
    bo.seed = static_cast<uint32_t>(options.seed);
    MakeHomographyBenchmark(photos_dir, bench_dir, bo);
  };
  // The benchmark's pairs, scanned once per folder.
  auto scanned = std::make_shared<std::pair<std::string, std::vector<HomographyPair>>>();
  v.score = [options, scanned](const std::string& bench_dir,
                               const std::string& detector,
                               const std::string& model) {
    if (scanned->first != bench_dir || scanned->second.empty())
      *scanned = {bench_dir, ScanHPatchesFolder(bench_dir)};
    HomographyEvalOptions eo;
    eo.features.detector = detector;
    eo.features.model = model;
    eo.features.num_keypoints = options.val_num_keypoints;
    eo.features.device = options.device;
    eo.dataset = "ness-train-validation";
    const EvalResult r = EvaluateHomography(scanned->second, eo);
    auto it = r.summaries.find("h_maa");
    return it == r.summaries.end() ? std::map<std::string, double>{} : it->second;
  };
  return v;
}

}  // namespace ness
