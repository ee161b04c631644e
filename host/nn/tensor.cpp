// SPDX-License-Identifier: MIT
// Blocked NCHW[16] tensors: allocation, channel views, and host packing to and from NCHW.
#include "host/nn/tensor.hpp"

#include <limits>

#include "ness/error.hpp"

#include "host/cl/cl_error.hpp"

namespace ness::host::nn {

TensorView TensorView::Channels(int c0, int count) const {
  if (c0 < 0 || count < 1 || c0 + count > c || c0 % kChannelBlock != 0) {
    throw InvalidArgument("TensorView::Channels(" + std::to_string(c0) + ", " +
                          std::to_string(count) + ") of " + ShapeString() +
                          ": need 0 <= c0, c0 % 16 == 0, count >= 1, c0 + count <= C");
  }
  TensorView v = *this;
  v.offset = offset + size_t(c0 / kChannelBlock) * block_stride();
  v.c = count;
  return v;
}

std::string TensorView::ShapeString() const {
  return "(" + std::to_string(n) + ", " + std::to_string(c) + ", " + std::to_string(h) + ", " +
         std::to_string(w) + ") " + RealName(real);
}

size_t BlockedElementCount(int n, int c, int h, int w) {
  const size_t blocks = (c + kChannelBlock - 1) / kChannelBlock;
  return size_t(n) * blocks * size_t(h + 2) * TensorView::Pitch(w) * kChannelBlock;
}

namespace {
// Calls f(blocked index, NCHW index) for every element of an (n, c, h, w) tensor.
template <typename F>
void ForEachElement(int n, int c, int h, int w, const F& f) {
  const size_t pitch = TensorView::Pitch(w);
  const size_t block = size_t(h + 2) * pitch * kChannelBlock;
  const size_t image = size_t((c + kChannelBlock - 1) / kChannelBlock) * block;
  for (int in = 0; in < n; ++in)
    for (int ic = 0; ic < c; ++ic)
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          f(in * image + (ic / kChannelBlock) * block +
                ((y + 1) * pitch + (x + 1)) * kChannelBlock + ic % kChannelBlock,
            ((size_t(in) * c + ic) * h + y) * w + x);
        }
}
}  // namespace

template <typename T>
std::vector<T> PackNchw(const T* nchw, int n, int c, int h, int w) {
  std::vector<T> out(BlockedElementCount(n, c, h, w), T(0));
  ForEachElement(n, c, h, w, [&](size_t blocked, size_t plain) { out[blocked] = nchw[plain]; });
  return out;
}

template <typename T>
std::vector<T> UnpackNchw(const std::vector<T>& blocked, int n, int c, int h, int w) {
  if (blocked.size() < BlockedElementCount(n, c, h, w)) {
    throw InvalidArgument("UnpackNchw: blocked data smaller than the shape needs");
  }
  std::vector<T> out(size_t(n) * c * h * w);
  ForEachElement(n, c, h, w, [&](size_t b, size_t plain) { out[plain] = blocked[b]; });
  return out;
}

template <typename T>
Tensor<T>::Tensor(const cl::Context& context, cl::CommandQueue& queue, int n, int c, int h, int w) {
  if (n < 1 || c < 1 || h < 1 || w < 1) {
    throw InvalidArgument("Tensor: every dimension must be >= 1, got (" + std::to_string(n) + ", " +
                          std::to_string(c) + ", " + std::to_string(h) + ", " + std::to_string(w) +
                          ")");
  }
  const size_t count = BlockedElementCount(n, c, h, w);
  if (count > size_t(std::numeric_limits<int>::max())) {
    throw InvalidArgument("Tensor: " + std::to_string(count) +
                          " elements exceed the kernels' 2^31 index range");
  }
  buffer_ = std::make_shared<DeviceBuffer<T>>(context, count);
  buffer_->Fill(queue, T(0));
  SetShape(n, c, h, w);
}

template <typename T>
Tensor<T> Tensor<T>::Reshaped(cl::CommandQueue& queue, int n, int c, int h, int w) const {
  const size_t count = BlockedElementCount(n, c, h, w);
  if (n < 1 || c < 1 || h < 1 || w < 1 || count > elements()) {
    throw InvalidArgument("Tensor::Reshaped: (" + std::to_string(n) + ", " + std::to_string(c) +
                          ", " + std::to_string(h) + ", " + std::to_string(w) + ") needs " +
                          std::to_string(count) + " elements, the storage holds " +
                          std::to_string(elements()));
  }
  Tensor t = *this;
  NESS_CL_CHECK(queue.enqueueFillBuffer(buffer_->buffer(), T(0), 0, count * sizeof(T)),
                "clEnqueueFillBuffer",
                "Tensor::Reshaped");
  t.SetShape(n, c, h, w);
  return t;
}

template <typename T>
void Tensor<T>::SetShape(int n, int c, int h, int w) {
  view_.buffer = buffer_->buffer();
  view_.offset = 0;
  view_.n = n;
  view_.c = c;
  view_.h = h;
  view_.w = w;
  view_.real = RealOf<T>();
  view_.image_stride = size_t(view_.blocks()) * view_.block_stride();
}

template <typename T>
void Tensor<T>::Upload(cl::CommandQueue& queue, const std::vector<T>& nchw) {
  if (nchw.size() != size_t(n()) * c() * h() * w()) {
    throw InvalidArgument("Tensor::Upload: " + std::to_string(nchw.size()) +
                          " values for a tensor " + view_.ShapeString());
  }
  buffer_->Write(queue, PackNchw(nchw.data(), n(), c(), h(), w()));
}

template <typename T>
std::vector<T> Tensor<T>::Download(cl::CommandQueue& queue) const {
  return UnpackNchw(buffer_->ToHost(queue), n(), c(), h(), w());
}

template std::vector<float> PackNchw(const float*, int, int, int, int);
template std::vector<double> PackNchw(const double*, int, int, int, int);
template std::vector<float> UnpackNchw(const std::vector<float>&, int, int, int, int);
template std::vector<double> UnpackNchw(const std::vector<double>&, int, int, int, int);
template class Tensor<float>;
template class Tensor<double>;

}  // namespace ness::host::nn
