// SPDX-License-Identifier: MIT
// RAII typed device buffers and views. A DeviceBuffer<T> owns `count` elements of T on one
// context (cl::Buffer releases on destruction); a BufferView<T> is an element range of one.
// Transfers are blocking unless stated; a zero-length buffer is valid and transfers nothing.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "ness/error.hpp"

#include "host/cl/cl_error.hpp"
#include "host/cl/opencl.hpp"

namespace ness::host {

template <typename T>
class BufferView;

template <typename T>
class DeviceBuffer {
 public:
  DeviceBuffer() = default;
  DeviceBuffer(const cl::Context& context, size_t count, cl_mem_flags flags = CL_MEM_READ_WRITE)
      : count_(count) {
    cl_int status = CL_SUCCESS;
    // OpenCL forbids zero-sized buffers: keep one element of storage, report size 0.
    buffer_ = cl::Buffer(context, flags, std::max<size_t>(count, 1) * sizeof(T), nullptr, &status);
    NESS_CL_CHECK(status, "clCreateBuffer", std::to_string(count * sizeof(T)) + " bytes");
  }

  size_t size() const { return count_; }
  size_t bytes() const { return count_ * sizeof(T); }
  const cl::Buffer& buffer() const { return buffer_; }
  cl::Buffer& buffer() { return buffer_; }

  // Copies `count` elements from host `data` to elements [offset, offset + count).
  void Write(cl::CommandQueue& queue, const T* data, size_t count, size_t offset = 0) {
    CheckRange(offset, count, "Write");
    if (count == 0) return;
    NESS_CL_CHECK(
        queue.enqueueWriteBuffer(buffer_, CL_TRUE, offset * sizeof(T), count * sizeof(T), data),
        "clEnqueueWriteBuffer",
        "");
  }
  void Write(cl::CommandQueue& queue, const std::vector<T>& data) {
    Write(queue, data.data(), data.size());
  }

  // Copies elements [offset, offset + count) to host `data`.
  void Read(cl::CommandQueue& queue, T* data, size_t count, size_t offset = 0) const {
    CheckRange(offset, count, "Read");
    if (count == 0) return;
    NESS_CL_CHECK(
        queue.enqueueReadBuffer(buffer_, CL_TRUE, offset * sizeof(T), count * sizeof(T), data),
        "clEnqueueReadBuffer",
        "");
  }
  std::vector<T> ToHost(cl::CommandQueue& queue) const {
    std::vector<T> out(count_);
    Read(queue, out.data(), count_);
    return out;
  }

  // Sets every element to `value` (asynchronous, ordered on the queue).
  void Fill(cl::CommandQueue& queue, const T& value) {
    if (count_ == 0) return;
    NESS_CL_CHECK(queue.enqueueFillBuffer(buffer_, value, 0, bytes()), "clEnqueueFillBuffer", "");
  }

  BufferView<T> View(size_t offset, size_t count);

 private:
  void CheckRange(size_t offset, size_t count, const char* what) const {
    if (offset > count_ || count > count_ - offset) {
      throw InvalidArgument(std::string("DeviceBuffer::") + what + ": range [" +
                            std::to_string(offset) + ", " + std::to_string(offset + count) +
                            ") outside a buffer of " + std::to_string(count_) + " elements");
    }
  }

  cl::Buffer buffer_;
  size_t count_ = 0;
};

// Elements [offset, offset + count) of a DeviceBuffer, with transfers relative to the view.
template <typename T>
class BufferView {
 public:
  BufferView(DeviceBuffer<T>* owner, size_t offset, size_t count)
      : owner_(owner), offset_(offset), count_(count) {}
  size_t offset() const { return offset_; }
  size_t size() const { return count_; }
  const cl::Buffer& buffer() const { return owner_->buffer(); }
  void Write(cl::CommandQueue& queue, const std::vector<T>& data) {
    if (data.size() > count_)
      throw InvalidArgument("BufferView::Write: more data than the view holds");
    owner_->Write(queue, data.data(), data.size(), offset_);
  }
  std::vector<T> ToHost(cl::CommandQueue& queue) const {
    std::vector<T> out(count_);
    owner_->Read(queue, out.data(), count_, offset_);
    return out;
  }

 private:
  DeviceBuffer<T>* owner_;
  size_t offset_;
  size_t count_;
};

template <typename T>
BufferView<T> DeviceBuffer<T>::View(size_t offset, size_t count) {
  CheckRange(offset, count, "View");
  return BufferView<T>(this, offset, count);
}

}  // namespace ness::host
