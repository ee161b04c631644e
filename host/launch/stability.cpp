// SPDX-License-Identifier: MIT
// StabilityLauncher: uploads images, keypoints and homography tables, then runs
// extract_windows -> displacements -> finalize on the runtime's in-order queue.
#include "host/launch/stability.hpp"

#include <algorithm>
#include <string>

#include "ness/error.hpp"

namespace ness::host {

StabilityLauncher::StabilityLauncher(Runtime& runtime,
                                     const StabilityGeometry& geometry,
                                     const StabilityLaunchConfig& config)
    : rt_(runtime), geometry_(geometry), config_(config) {
  vec_ = config.vec > 0 ? config.vec : (rt_.is_cpu() ? 16 : 1);
  if (vec_ != 1 && vec_ != 2 && vec_ != 4 && vec_ != 8 && vec_ != 16)
    throw InvalidArgument("StabilityLauncher: vec must be 1, 2, 4, 8 or 16, got " +
                          std::to_string(vec_));
  const std::string defines =
      "-DVEC=" + std::to_string(vec_) + " -DNMS=" + std::to_string(geometry.nms) +
      " -DBORDER=" + std::to_string(geometry.border) + " -DDEBUG_OUT=" + (config.debug ? "1" : "0");
  const std::string file = "stability/stability.cl";
  extract_ = rt_.GetKernel(file, "stability_extract_windows", defines);
  displacements_ = rt_.GetKernel(file, "stability_displacements", defines);
  finalize_ = rt_.GetKernel(file, "stability_finalize", defines);
}

template <typename T>
void StabilityLauncher::Ensure(DeviceBuffer<T>* buffer, size_t count) {
  count = std::max<size_t>(count, 1);
  if (buffer->size() < count) *buffer = DeviceBuffer<T>(rt_.context(), count);
}

StabilityOutput StabilityLauncher::Run(const std::vector<cv::Mat>& images,
                                       const std::vector<StabilityKeypoint>& keypoints,
                                       const StabilityTables& tables,
                                       KernelTimer* timer) {
  const int n = static_cast<int>(keypoints.size());
  const int m = tables.num_homographies;
  const int p = geometry_.patch();
  StabilityOutput out;
  if (n == 0) return out;

  // Images, concatenated row-major.
  std::vector<cl_int4> image_info(images.size());
  size_t total_pixels = 0;
  for (size_t i = 0; i < images.size(); ++i) {
    if (images[i].type() != CV_32FC1 || images[i].empty())
      throw InvalidArgument("stability: image " + std::to_string(i) +
                            " must be a non-empty CV_32FC1 grey image");
    image_info[i] = {{static_cast<cl_int>(total_pixels), images[i].cols, images[i].rows, 0}};
    total_pixels += images[i].total();
  }
  if (total_pixels > (size_t)INT32_MAX) throw InvalidArgument("stability: images too large");
  std::vector<float> pixels(total_pixels);
  for (size_t i = 0; i < images.size(); ++i) {
    float* dst = pixels.data() + image_info[i].s[0];
    for (int r = 0; r < images[i].rows; ++r)
      std::copy_n(images[i].ptr<float>(r), images[i].cols, dst + (size_t)r * images[i].cols);
  }
  std::vector<cl_int4> kp(n);
  for (int k = 0; k < n; ++k) {
    const auto& key = keypoints[k];
    if (key.image < 0 || key.image >= static_cast<int>(images.size()))
      throw InvalidArgument("stability: keypoint " + std::to_string(k) + " names image " +
                            std::to_string(key.image) + " of " + std::to_string(images.size()));
    const cv::Mat& im = images[key.image];
    if (key.col < 0 || key.col >= im.cols || key.row < 0 || key.row >= im.rows)
      throw InvalidArgument("stability: keypoint " + std::to_string(k) + " at pixel (" +
                            std::to_string(key.col) + ", " + std::to_string(key.row) +
                            ") is outside its " + std::to_string(im.cols) + " x " +
                            std::to_string(im.rows) + " image");
    kp[k] = {{key.image, key.col, key.row, 0}};
  }

  auto& q = rt_.queue();
  Ensure(&pixels_, total_pixels);
  Ensure(&images_, image_info.size());
  Ensure(&offsets_, tables.offsets.size());
  Ensure(&weights_, tables.weights.size());
  Ensure(&fractions_, tables.fractions.size());
  Ensure(&displacements_table_, tables.displacements.size());
  pixels_.Write(q, pixels.data(), pixels.size());
  images_.Write(q, image_info.data(), image_info.size());
  offsets_.Write(q, tables.offsets.data(), tables.offsets.size());
  weights_.Write(q, tables.weights.data(), tables.weights.size());
  fractions_.Write(q, tables.fractions.data(), tables.fractions.size());
  displacements_table_.Write(q, tables.displacements.data(), tables.displacements.size());

  out.lambda.resize(n);
  out.repeatability.resize(n);
  if (config_.debug) {
    out.argmax.resize((size_t)n * m);
    out.patches.resize((size_t)n * m * p * p);
  }
  const int batch = std::max(vec_, config_.max_keypoints_per_launch / vec_ * vec_);
  for (int begin = 0; begin < n; begin += batch)
    RunBatch(kp, begin, std::min(batch, n - begin), tables, timer, &out);
  return out;
}

void StabilityLauncher::RunBatch(const std::vector<cl_int4>& kp,
                                 int begin,
                                 int n,
                                 const StabilityTables& tables,
                                 KernelTimer* timer,
                                 StabilityOutput* out) {
  const int m = tables.num_homographies;
  const int p = geometry_.patch();
  const int num_blocks = (n + vec_ - 1) / vec_;
  const int num_slots = num_blocks * vec_;
  const int per_chunk =
      config_.homographies_per_chunk > 0 ? config_.homographies_per_chunk : (rt_.is_cpu() ? m : 4);
  const int num_chunks = (m + per_chunk - 1) / per_chunk;
  const int win = 2 * tables.radius + 1;
  auto& q = rt_.queue();

  Ensure(&keypoints_, n);
  Ensure(&windows_, (size_t)num_slots * win * win);
  Ensure(&partial_, (size_t)num_chunks * 4 * num_slots);
  Ensure(&lambda_, n);
  Ensure(&rs_, n);
  const size_t debug_pairs = config_.debug ? (size_t)num_slots * m : 1;
  Ensure(&argmax_, debug_pairs);
  Ensure(&patches_, config_.debug ? debug_pairs * p * p : 1);
  keypoints_.Write(q, kp.data() + begin, n);

  const cl_int radius = tables.radius;
  SetArgs(extract_, pixels_, images_, keypoints_, n, radius, windows_);
  Launch(q, extract_, cl::NDRange(win, num_blocks), cl::NullRange, timer);

  SetArgs(displacements_,
          windows_,
          radius,
          offsets_,
          weights_,
          fractions_,
          displacements_table_,
          m,
          per_chunk,
          partial_,
          argmax_,
          patches_);
  Launch(q,
         displacements_,
         cl::NDRange(num_blocks, num_chunks),
         OneItemGroupsOnCpu(rt_.is_cpu()),
         timer);

  SetArgs(finalize_, partial_, num_slots, num_chunks, n, m, lambda_, rs_);
  Launch(q, finalize_, cl::NDRange(RoundUp(n, 64)), cl::NDRange(64), timer);

  lambda_.Read(q, out->lambda.data() + begin, n);
  rs_.Read(q, out->repeatability.data() + begin, n);
  if (config_.debug) {
    argmax_.Read(q, out->argmax.data() + (size_t)begin * m, (size_t)n * m);
    patches_.Read(q, out->patches.data() + (size_t)begin * m * p * p, (size_t)n * m * p * p);
  }
}

}  // namespace ness::host
