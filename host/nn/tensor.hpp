// SPDX-License-Identifier: MIT
// Device tensors of the NeSS U-Net (docs/algorithm.md section 6, docs/engine.md section 2): a
// channel-blocked NCHW[c] layout with a physical zero halo, views for channel slices (free
// concatenation), 1-D parameter spans, and conversion to and from plain NCHW on the host.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "host/buffer.hpp"
#include "host/cl/opencl.hpp"

namespace ness::host::nn {

// Element type of a tensor: fp32 for the engine, fp64 for gradient checks (kernels built with
// -DREAL=double).
enum class Real { kFloat, kDouble };
inline size_t RealBytes(Real r) { return r == Real::kFloat ? 4 : 8; }
inline const char* RealName(Real r) { return r == Real::kFloat ? "float" : "double"; }
template <typename T>
constexpr Real RealOf();
template <>
constexpr Real RealOf<float>() {
  return Real::kFloat;
}
template <>
constexpr Real RealOf<double>() {
  return Real::kDouble;
}

// Channel block CB of the CPU profile: one float16 holds the 16 channels of one pixel.
constexpr int kChannelBlock = 16;
// Interior row lengths are padded to a multiple of this many pixels, so register tiles of up
// to 16 pixels never need a bounds check on loads.
constexpr int kPitchAlign = 16;

// THE LAYOUT. A tensor of logical shape (N, C, H, W) is stored as
//   [n][cb][yp][xp][l],  cb in [0, ceil(C/16)), yp in [0, H+2), xp in [0, pitch(W)), l in [0,16)
// where channel c = 16*cb + l and logical pixel (y, x) sits at (yp, xp) = (y+1, x+1);
//   pitch(W) = RoundUp(W, 16) + 2   (pixels per stored row).
// Element index of (n, c, y, x), relative to the view's offset:
//   n*image_stride + (c/16)*block_stride + ((y+1)*pitch + (x+1))*16 + c%16,
//   block_stride = (H+2)*pitch*16, image_stride >= blocks*block_stride (larger in channel views).
// INVARIANT kept by every kernel: everything that is not an interior element of a real channel
// (the halo row/column on each side, the columns beyond W up to the pitch, and the channels
// c >= C of the last block) holds 0. Kernels write interior elements only (and write 0 into the
// padded channels of their output), so a buffer zeroed once at allocation keeps its halo.
struct TensorView {
  cl::Buffer buffer;        // the storage (shared with the owning Tensor)
  size_t offset = 0;        // element offset of (n=0, cb=0, yp=0, xp=0, l=0)
  size_t image_stride = 0;  // elements between consecutive images
  int n = 0, c = 0, h = 0, w = 0;
  Real real = Real::kFloat;

  int blocks() const { return (c + kChannelBlock - 1) / kChannelBlock; }
  int pitch() const { return Pitch(w); }
  size_t block_stride() const { return size_t(h + 2) * pitch() * kChannelBlock; }
  static int Pitch(int width) { return (width + kPitchAlign - 1) / kPitchAlign * kPitchAlign + 2; }
  // Channels [c0, c0 + count) of this view as a tensor of `count` channels. c0 % 16 == 0 and
  // count > 0 are required (throws InvalidArgument). Writes into the slice leave the other
  // channels untouched; this is how concatenation is done.
  TensorView Channels(int c0, int count) const;
  // A description for error messages: "(N, C, H, W) float".
  std::string ShapeString() const;
};

// Elements [offset, offset + count) of a device buffer: weights, biases, BN vectors, Adam
// state, keypoints, losses. Layouts are documented by each launcher.
struct SpanView {
  cl::Buffer buffer;
  size_t offset = 0;
  size_t count = 0;
  Real real = Real::kFloat;
};

// Host-side conversions between plain NCHW (contiguous [n][c][y][x]) and the blocked layout
// above with image_stride = blocks*block_stride. Packing writes zeros everywhere else.
size_t BlockedElementCount(int n, int c, int h, int w);
template <typename T>
std::vector<T> PackNchw(const T* nchw, int n, int c, int h, int w);
template <typename T>
std::vector<T> UnpackNchw(const std::vector<T>& blocked, int n, int c, int h, int w);

// An owning tensor: a zero-filled device buffer in the layout above (image_stride =
// blocks*block_stride). Copyable (copies share the buffer).
template <typename T>
class Tensor {
 public:
  Tensor() = default;
  // Allocates and zero-fills (asynchronously, on `queue`). Throws InvalidArgument when a
  // dimension is < 1 or the tensor exceeds 2^31 elements (kernels index with int).
  Tensor(const cl::Context& context, cl::CommandQueue& queue, int n, int c, int h, int w);

  // This tensor's storage as a tensor of shape (n, c, h, w), its first BlockedElementCount
  // elements zero-filled (asynchronously, on `queue`), so the new shape's halo holds 0.
  // Requires BlockedElementCount(n, c, h, w) <= elements() (throws InvalidArgument).
  Tensor Reshaped(cl::CommandQueue& queue, int n, int c, int h, int w) const;

  const TensorView& view() const { return view_; }
  TensorView Channels(int c0, int count) const { return view_.Channels(c0, count); }
  int n() const { return view_.n; }
  int c() const { return view_.c; }
  int h() const { return view_.h; }
  int w() const { return view_.w; }
  // Elements of the storage (at least the shape's BlockedElementCount; more after Reshaped).
  size_t elements() const { return buffer_ ? buffer_->size() : 0; }

  // Blocking transfers of the logical tensor as plain NCHW (n*c*h*w values).
  void Upload(cl::CommandQueue& queue, const std::vector<T>& nchw);
  std::vector<T> Download(cl::CommandQueue& queue) const;
  // The raw blocked storage, halo included (for tests of the invariant).
  std::vector<T> DownloadRaw(cl::CommandQueue& queue) const { return buffer_->ToHost(queue); }
  void UploadRaw(cl::CommandQueue& queue, const std::vector<T>& raw) { buffer_->Write(queue, raw); }

 private:
  void SetShape(int n, int c, int h, int w);

  std::shared_ptr<DeviceBuffer<T>> buffer_;
  TensorView view_;
};

// A 1-D device array owning its buffer, with a SpanView of all of it.
template <typename T>
class DeviceArray {
 public:
  DeviceArray() = default;
  DeviceArray(const cl::Context& context, size_t count)
      : buffer_(std::make_shared<DeviceBuffer<T>>(context, count)) {}
  SpanView span() const { return SpanView{buffer_->buffer(), 0, buffer_->size(), RealOf<T>()}; }
  SpanView Span(size_t offset, size_t count) const;  // throws InvalidArgument if out of range
  size_t size() const { return buffer_ ? buffer_->size() : 0; }
  DeviceBuffer<T>& buffer() { return *buffer_; }
  const DeviceBuffer<T>& buffer() const { return *buffer_; }

 private:
  std::shared_ptr<DeviceBuffer<T>> buffer_;
};

template <typename T>
SpanView DeviceArray<T>::Span(size_t offset, size_t count) const {
  if (offset > size() || count > size() - offset) {
    throw InvalidArgument("DeviceArray::Span: [" + std::to_string(offset) + ", " +
                          std::to_string(offset + count) + ") outside an array of " +
                          std::to_string(size()) + " elements");
  }
  return SpanView{buffer_->buffer(), offset, count, RealOf<T>()};
}

}  // namespace ness::host::nn
