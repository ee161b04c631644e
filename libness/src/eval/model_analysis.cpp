// SPDX-License-Identifier: MIT
// `ness eval model` (ness/eval/model_analysis.hpp): predicted NeSS against measured lambda on
// every Shi-Tomasi candidate of held-out images.
#include "ness/eval/model_analysis.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "ness/detector.hpp"
#include "ness/error.hpp"
#include "ness/image_input.hpp"
#include "ness/ness_model.hpp"

#include "base/util/check_options.hpp"

namespace ness {
namespace {

std::vector<double> Ranks(const std::vector<double>& v) {
  std::vector<size_t> order(v.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return v[a] < v[b]; });
  std::vector<double> rank(v.size());
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    while (j + 1 < order.size() && v[order[j + 1]] == v[order[i]]) ++j;
    const double r = 0.5 * (i + j);  // average rank of the tie group
    for (size_t t = i; t <= j; ++t) rank[order[t]] = r;
    i = j + 1;
  }
  return rank;
}

CorrelationGroup Summarise(const std::vector<double>& ness, const std::vector<double>& lambda) {
  CorrelationGroup g;
  g.count = static_cast<int>(ness.size());
  if (ness.empty()) return g;
  g.spearman = SpearmanCorrelation(ness, lambda);
  std::vector<double> ln, ll;
  for (size_t i = 0; i < ness.size(); ++i) {
    ln.push_back(std::log1p(ness[i]));
    ll.push_back(std::log1p(lambda[i]));
  }
  g.pearson_log = PearsonCorrelation(ln, ll);
  g.mean_ness = std::accumulate(ness.begin(), ness.end(), 0.0) / ness.size();
  g.mean_lambda = std::accumulate(lambda.begin(), lambda.end(), 0.0) / lambda.size();
  return g;
}

}  // namespace

double PearsonCorrelation(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size() || a.size() < 2) return 0;
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / a.size();
  const double mb = std::accumulate(b.begin(), b.end(), 0.0) / b.size();
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0;
}

double SpearmanCorrelation(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size() || a.size() < 2) return 0;
  return PearsonCorrelation(Ranks(a), Ranks(b));
}

bool ModelAnalysisOptions::Check(std::string* error) const {
  std::ostringstream msg;
  std::string e;
  if (model.empty()) {
    msg << "Invalid ModelAnalysisOptions::model = ''. Violated constraint: a model file";
  } else if (num_keypoints < 1) {
    msg << "Invalid ModelAnalysisOptions::num_keypoints = " << num_keypoints
        << ". Violated constraint: >= 1";
  } else if (!(shi_threshold >= 0) || !std::isfinite(shi_threshold)) {
    msg << "Invalid ModelAnalysisOptions::shi_threshold = " << shi_threshold
        << ". Violated constraint: finite and >= 0";
  } else if (border < 2) {
    msg << "Invalid ModelAnalysisOptions::border = " << border << ". Violated constraint: >= 2";
  } else if (!stability.Check(&e) || !device.Check(&e)) {
    msg << e;
  }
  if (msg.str().empty()) return true;
  if (error) *error = msg.str();
  return false;
}

ModelAnalysis AnalyseModel(const std::vector<std::string>& images, const ModelAnalysisOptions& o) {
  util::ThrowIfInvalid(o);
  if (images.empty()) throw InvalidArgument("AnalyseModel: no images");
  DetectorOptions all;
  all.num_keypoints = 1 << 24;  // every candidate
  all.border = o.border;
  all.subpixel = false;
  all.device = o.device;
  auto candidates = Detector::Create(all);
  DetectorOptions st = all;
  st.num_keypoints = o.num_keypoints;
  auto shi_tomasi = Detector::Create(st);
  DetectorOptions ns = st;
  ns.kind = DetectorKind::kNessSt;
  ns.model_path = o.model;
  auto ness_st = Detector::Create(ns);
  auto model = NessModel::Load(o.model, o.device);
  auto scorer = StabilityScorer::Create(o.stability, o.device);
  const std::vector<Homography> homographies = HomographySampler(o.stability).Sample();
  std::vector<double> n_all, l_all, n_sal, l_sal, n_weak, l_weak;
  size_t ness_weak = 0, ness_total = 0, st_weak = 0, st_total = 0;
  ModelAnalysis out;
  for (const auto& path : images) {
    const cv::Mat image = LoadImage(path);
    const Detection c = candidates->Detect(image);
    const cv::Mat ness = model->ComputeMap(image);
    std::vector<cv::Point> pixels;
    for (const auto& k : c.keypoints) pixels.push_back(KeypointPixel(k, image.cols, image.rows));
    const StabilityResult lambda = scorer->Compute(ToGrayFloat(image), pixels, homographies);
    for (size_t i = 0; i < pixels.size(); ++i) {
      const double n = ness.at<float>(pixels[i].y, pixels[i].x), l = lambda.lambda[i];
      n_all.push_back(n);
      l_all.push_back(l);
      const bool salient = c.keypoints[i].base_score > o.shi_threshold;
      (salient ? n_sal : n_weak).push_back(n);
      (salient ? l_sal : l_weak).push_back(l);
    }
    for (const auto& k : ness_st->Detect(image).keypoints) {
      ness_weak += k.base_score <= o.shi_threshold ? 1 : 0;
      ++ness_total;
    }
    for (const auto& k : shi_tomasi->Detect(image).keypoints) {
      st_weak += k.base_score <= o.shi_threshold ? 1 : 0;
      ++st_total;
    }
    ++out.num_images;
  }
  out.all = Summarise(n_all, l_all);
  out.salient = Summarise(n_sal, l_sal);
  out.weak = Summarise(n_weak, l_weak);
  out.ness_st_weak_fraction = ness_total ? static_cast<double>(ness_weak) / ness_total : 0;
  out.shi_tomasi_weak_fraction = st_total ? static_cast<double>(st_weak) / st_total : 0;
  return out;
}

}  // namespace ness
