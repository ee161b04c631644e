// SPDX-License-Identifier: MIT
// `ness eval model`: how well a NeSS model predicts what it is trained to predict. On held-out
// images, every Shi-Tomasi NMS candidate gets its predicted NeSS (the U-Net map at its pixel)
// and its measured stability score lambda (m random homographies, ness/stability.hpp); the
// report gives rank (Spearman) and linear (Pearson, on log(1 + x)) correlations overall and
// split at t_Shi (the training mask: the network is only supervised on S > t_Shi), and how many
// of NeSS-ST's top-k keypoints fall below t_Shi.
#pragma once

#include <string>
#include <vector>

#include "ness/device.hpp"
#include "ness/stability.hpp"

namespace ness {

struct ModelAnalysisOptions {
  std::string model;             // NeSS model (safetensors); required
  int num_keypoints = 2048;      // k of the NeSS-ST selection whose saliency is reported (>= 1)
  float shi_threshold = 0.005f;  // t_Shi of the split ([0, 1] grey scale; finite, >= 0)
  int border = 27;               // candidates this close to an edge are skipped (>= 2)
  StabilityOptions stability;    // m, d, seed of the measured lambda
  DeviceOptions device;
  bool Check(std::string* error) const;
};

struct CorrelationGroup {
  int count = 0;
  double spearman = 0;     // rank correlation of NeSS and lambda (ties: average ranks)
  double pearson_log = 0;  // Pearson correlation of log(1 + NeSS) and log(1 + lambda)
  double mean_ness = 0, mean_lambda = 0;
};

struct ModelAnalysis {
  CorrelationGroup all, salient, weak;  // every candidate; S > t_Shi; S <= t_Shi
  // Of NeSS-ST's top k per image (pooled): the fraction with S <= t_Shi, and the same for
  // Shi-Tomasi's own top k.
  double ness_st_weak_fraction = 0;
  double shi_tomasi_weak_fraction = 0;
  int num_images = 0;
};

// images: file paths. Throws IoError naming an unreadable image, InvalidArgument on options.
ModelAnalysis AnalyseModel(const std::vector<std::string>& images,
                           const ModelAnalysisOptions& options);

// Spearman's rank correlation of two equally long samples (average ranks for ties; 0 when
// either is constant or shorter than 2).
double SpearmanCorrelation(const std::vector<double>& a, const std::vector<double>& b);
double PearsonCorrelation(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace ness
