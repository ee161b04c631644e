// SPDX-License-Identifier: MIT
// The NeSS U-Net engine on the device (docs/algorithm.md sections 6-7): parameters in one device
// array (canonical PyTorch layouts, what Adam updates) plus packed copies for the kernels, the
// forward graph in inference mode (running statistics) or training mode (batch statistics),
// backward through every layer, the masked keypoint loss and Adam. Activations come from a
// TensorPool (released as soon as they are dead); every call enqueues asynchronously and
// synchronises at most once. Not thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "host/launch/nn/adam.hpp"
#include "host/launch/nn/nn_context.hpp"
#include "host/nn/collective.hpp"
#include "host/nn/safetensors.hpp"
#include "host/nn/tensor_pool.hpp"
#include "host/nn/unet_arch.hpp"

namespace ness::host::nn {

// Sizes of the device memory the engine holds (bytes).
struct UNetMemory {
  size_t parameters = 0;   // params, running statistics, packed weights
  size_t training = 0;     // gradients, Adam moments, keypoint/loss buffers
  size_t activations = 0;  // the tensor pool (activations and activation gradients)
  size_t scratch = 0;      // reduction partials, saved BN statistics, max-pool argmax,
                           // the launchers' shared scratch (Winograd weights)
  size_t peak = 0;         // the largest total seen so far
  size_t total() const { return parameters + training + activations + scratch; }
};

template <typename T>
class UNetEngine {
 public:
  // The weights start at InitialWeights(arch, seed). Throws InvalidArgument for a bad arch, or
  // when an up block's input width is not a multiple of 16 (the concatenation writes channel
  // slices that must start on a channel block).
  UNetEngine(Runtime& rt, const UNetArch& arch, uint64_t seed = 0, KernelTimer* timer = nullptr);
  ~UNetEngine();

  const UNetArch& arch() const { return arch_; }
  NnContext& context() { return ctx_; }

  // Replaces every tensor (validated against arch(); IoError naming `source`), uploads, repacks.
  void SetWeights(const TensorFile& weights, const std::string& source = "weights");
  // Parameters, running statistics and num_batches_tracked (blocking).
  TensorFile GetWeights();
  // Gradients of the last Backward / TrainStep, keyed by parameter name (blocking).
  TensorFile GetGradients();

  // The trainable parameters as one array (the layout Adam updates), for tests and tools:
  // the offset of a trainable tensor's first element (InvalidArgument for other names), a
  // blocking download, and an upload that also repacks the kernel copies.
  size_t ParameterOffset(const std::string& name) const;
  std::vector<T> GetParameterArray();
  void SetParameterArray(const std::vector<T>& values);

  // Forward of input (N, in_channels, H, W), H and W multiples of arch().size_multiple(), as a
  // device tensor. training: batch statistics (running ones updated; needs N*H*W >= 2 at the
  // coarsest level) and every activation kept for Backward. Returns the clamped output
  // (N, out_channels, H, W), valid until the next Forward. Asynchronous.
  TensorView Forward(const TensorView& input, bool training);
  // Convenience: uploads plain NCHW host values, runs Forward, downloads the output (one sync).
  std::vector<T> Run(const std::vector<T>& nchw, int n, int h, int w, bool training);

  // Backward of the last training Forward, from the gradient w.r.t. its clamped output
  // (N, out_channels, H, W; the clamp passes gradient inside [min, max] only). Fills the
  // gradients. Asynchronous.
  void Backward(const TensorView& d_output);

  // The masked loss of docs/algorithm.md section 7 on the output of the last Forward sampled at
  // keypoints (N*K*2 values [n][k][{x, y}], pixel-centre convention), with targets and mask (N*K),
  // then its backward into the gradients (asynchronous). Returns the device span [L, images
  // counted, L_0, ..., L_{N-1}].
  SpanView LossAndBackward(const std::vector<T>& keypoints,
                           const std::vector<T>& targets,
                           const std::vector<T>& mask,
                           int keypoints_per_image);

  // One Adam step on the gradients (step counter kept here, 1-based), then repacks. Async.
  void AdamUpdate(const AdamOptions& options);

  struct StepResult {
    double loss = 0;
    int images_counted = 0;
  };
  // One training step: upload, Forward(training), loss, Backward, Adam; reads the loss back
  // (the step's only synchronisation).
  StepResult TrainStep(const std::vector<T>& nchw,
                       int n,
                       int h,
                       int w,
                       const std::vector<T>& keypoints,
                       const std::vector<T>& targets,
                       const std::vector<T>& mask,
                       int keypoints_per_image,
                       const AdamOptions& options);

  // Data-parallel training (docs/training.md, section "Data-parallel training"): every rank's
  // engine holds the same weights and gets its slice of each batch (consecutive images, in rank
  // order). Training forwards and backwards then take the BatchNorm statistics of the whole
  // batch (bit for bit the single-process ones), the loss divides by the whole batch's image
  // count (LossAndBackward's L is this rank's share: the ranks' L sum to the batch's), and
  // AdamUpdate first sums the ranks' gradients in rank order, so the ranks stay identical.
  // Inference forwards exchange nothing. nullptr (the default): one process. The collective must
  // outlive its use here.
  void SetCollective(Collective* ranks);
  Collective* collective() const;

  long long adam_steps() const { return adam_steps_; }
  // Adam state for training checkpoints: the first and second moments in the parameter-array
  // layout (GetParameterArray) and the step counter t. Get blocks; Set uploads (blocking) and
  // must follow SetWeights, which restarts the optimiser. Set throws InvalidArgument for wrong
  // sizes or a negative step.
  void GetAdamState(std::vector<T>* m, std::vector<T>* v);
  void SetAdamState(const std::vector<T>& m, const std::vector<T>& v, long long step);
  // The clamped output of the last Forward as plain NCHW (blocking).
  std::vector<T> DownloadOutput();
  UNetMemory memory() const;
  // Frees the activation pool (next Forward reallocates), e.g. when the input size changes.
  void ReleaseActivations();

 private:
  struct Impl;
  void Repack();
  UNetArch arch_;
  NnContext ctx_;
  std::unique_ptr<Impl> impl_;
  long long adam_steps_ = 0;
};

extern template class UNetEngine<float>;
extern template class UNetEngine<double>;

}  // namespace ness::host::nn
