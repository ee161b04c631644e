// SPDX-License-Identifier: MIT
// Reference comparison with pydegensac (the authors' F estimator), driven by
// degensac_compare_test.sh: `write DIR` stores synthetic dominant-plane scenes (matches, K, GT);
// pydegensac_reference.py writes pydegensac's F and inlier mask per scene; `compare DIR` runs
// our OpenCV USAC path on the same matches, passes pydegensac's F through the same E + recoverPose
// steps (docs/evaluation.md section 5.2), prints both pose errors and fails when ours is worse by >
// 0.5 degree on average (rotation or translation).
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <string>

#include "ness/eval/pose.hpp"
#include "ness/eval/pose_metrics.hpp"

#include "tests/eval/pose/synthetic_scene.hpp"

namespace {

constexpr int kScenes = 20;
constexpr double kThresholdPx = 1.0;

std::string ScenePath(const std::string& dir, int i, const char* what) {
  return dir + "/scene" + std::to_string(i) + "_" + what + ".txt";
}

int Write(const std::string& dir) {
  std::mt19937 rng(20231001);
  for (int i = 0; i < kScenes; ++i) {
    ness::test::SceneSpec spec;
    spec.num_points = 700;
    spec.noise_px = 0.5;
    spec.outlier_fraction = 0.25;
    spec.plane_fraction = 0.85;  // a dominant plane, few off-plane inliers
    spec.rotation_deg = 10;
    const auto s = ness::test::MakeScene(spec, rng);
    std::ofstream m(ScenePath(dir, i, "matches"));
    m.precision(17);
    for (size_t k = 0; k < s.p0.size(); ++k)
      m << s.p0[k].x << " " << s.p0[k].y << " " << s.p1[k].x << " " << s.p1[k].y << "\n";
    std::ofstream g(ScenePath(dir, i, "gt"));
    g.precision(17);
    for (double v : s.K0.val) g << v << " ";
    for (double v : s.K1.val) g << v << " ";
    for (double v : s.gt.R.val) g << v << " ";
    for (int k = 0; k < 3; ++k) g << s.gt.t[k] << " ";
    g << "\n";
  }
  std::printf("wrote %d scenes to %s (threshold %.2f px)\n", kScenes, dir.c_str(), kThresholdPx);
  return 0;
}

int Compare(const std::string& dir) {
  double sum_ours[2] = {0, 0}, sum_ref[2] = {0, 0};
  for (int i = 0; i < kScenes; ++i) {
    std::vector<cv::Point2d> p0, p1;
    {
      std::ifstream m(ScenePath(dir, i, "matches"));
      double a, b, c, d;
      while (m >> a >> b >> c >> d) {
        p0.emplace_back(a, b);
        p1.emplace_back(c, d);
      }
    }
    cv::Matx33d K0, K1;
    ness::RelativePose gt;
    {
      std::ifstream g(ScenePath(dir, i, "gt"));
      for (double& v : K0.val) g >> v;
      for (double& v : K1.val) g >> v;
      for (double& v : gt.R.val) g >> v;
      for (int k = 0; k < 3; ++k) g >> gt.t[k];
      if (!g) {
        std::fprintf(stderr, "cannot read %s\n", ScenePath(dir, i, "gt").c_str());
        return 1;
      }
    }
    ness::FundamentalOptions o;
    o.threshold_px = kThresholdPx;
    if (const char* preset = std::getenv("NESS_USAC_PRESET"))
      o.preset = ness::ParseUsacPreset(preset);
    const ness::PoseEstimate ours = ness::EstimatePoseFundamental(p0, p1, K0, K1, o);
    const ness::PoseError eo = ness::ComputePoseError(ours, gt);
    // pydegensac: F (9 numbers) then the 0/1 mask.
    ness::PoseEstimate ref;
    std::ifstream r(ScenePath(dir, i, "pydegensac"));
    if (!r) {
      std::fprintf(stderr,
                   "missing %s (pydegensac_reference.py did not run)\n",
                   ScenePath(dir, i, "pydegensac").c_str());
      return 1;
    }
    cv::Matx33d F;
    for (double& v : F.val) r >> v;
    std::vector<cv::Point2d> n0, n1;
    int flag, k = 0;
    const cv::Matx33d K0i = K0.inv(), K1i = K1.inv();
    while (r >> flag) {
      if (flag) {
        const cv::Vec3d a = K0i * cv::Vec3d(p0[k].x, p0[k].y, 1),
                        b = K1i * cv::Vec3d(p1[k].x, p1[k].y, 1);
        n0.emplace_back(a[0] / a[2], a[1] / a[2]);
        n1.emplace_back(b[0] / b[2], b[1] / b[2]);
      }
      ++k;
    }
    if (n0.size() >= 7) {
      cv::Mat R, t;
      cv::recoverPose(cv::Mat(K1.t() * F * K0), n0, n1, cv::Mat::eye(3, 3, CV_64F), R, t);
      ref.success = true;
      ref.pose.R = cv::Matx33d(R);
      ref.pose.t = cv::Vec3d(t);
    }
    const ness::PoseError er = ness::ComputePoseError(ref, gt);
    std::printf(
        "scene %2d: ours R %.3f t %.3f deg (%d inliers) | pydegensac R %.3f t %.3f deg (%zu "
        "inliers)\n",
        i,
        eo.rotation_deg,
        eo.translation_deg,
        ours.num_inliers,
        er.rotation_deg,
        er.translation_deg,
        n0.size());
    sum_ours[0] += eo.rotation_deg;
    sum_ours[1] += eo.translation_deg;
    sum_ref[0] += er.rotation_deg;
    sum_ref[1] += er.translation_deg;
  }
  const double mo_r = sum_ours[0] / kScenes, mo_t = sum_ours[1] / kScenes;
  const double mr_r = sum_ref[0] / kScenes, mr_t = sum_ref[1] / kScenes;
  std::printf(
      "mean: ours R %.3f t %.3f deg | pydegensac R %.3f t %.3f deg\n", mo_r, mo_t, mr_r, mr_t);
  if (mo_r > mr_r + 0.5 || mo_t > mr_t + 0.5) {
    std::printf("FAIL: ours is worse than pydegensac by more than 0.5 degree on average\n");
    return 1;
  }
  std::printf("PASS\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s write|compare DIR\n", argv[0]);
    return 2;
  }
  const std::string mode = argv[1];
  if (mode == "write") return Write(argv[2]);
  if (mode == "compare") return Compare(argv[2]);
  return 2;
}
