// SPDX-License-Identifier: MIT
// A small host model for testing the training loop without the U-Net: a per-pixel linear map
// from RGB to the grey value of the right-hand neighbour, trained with Adam in float on pixels
// drawn from the homography seed (so that seed matters as the real sampler's does). Its state is
// saved and restored like the U-Net's (model tensors, Adam m/v, step, an int64 counter).
#pragma once

#include <cmath>

#include "ness/error.hpp"

#include "libness/src/training/counter_rng.hpp"
#include "libness/src/training/training_loop.hpp"

namespace ness::test {

class ToyTrainModel : public training::TrainModel {
 public:
  static constexpr int kParams = 4;

  training::StepStats Step(const training::TrainingBatch& b, uint64_t seed) override {
    training::CounterRng rng(seed);
    float grad[kParams] = {0, 0, 0, 0};
    double loss = 0;
    const int samples = 64;
    const size_t plane = size_t(b.height) * b.width;
    for (int n = 0; n < b.batch_size; ++n) {
      for (int k = 0; k < samples; ++k) {
        const int x = static_cast<int>(rng.Below(b.width - 1)),
                  y = static_cast<int>(rng.Below(b.height));
        const size_t i = size_t(y) * b.width + x;
        const float* rgb = b.rgb.data() + size_t(n) * 3 * plane;
        const float in[kParams] = {rgb[i], rgb[plane + i], rgb[2 * plane + i], 1.0f};
        float pred = 0;
        for (int p = 0; p < kParams; ++p) pred += w_[p] * in[p];
        const float err = pred - b.grey[n * plane + i + 1];
        loss += 0.5 * err * err;
        for (int p = 0; p < kParams; ++p) grad[p] += err * in[p] / (samples * b.batch_size);
      }
    }
    ++step_;
    ++count_;
    const float lr = 0.05f, b1 = 0.9f, b2 = 0.999f;
    for (int p = 0; p < kParams; ++p) {
      m_[p] = b1 * m_[p] + (1 - b1) * grad[p];
      v_[p] = b2 * v_[p] + (1 - b2) * grad[p] * grad[p];
      const float mh = m_[p] / (1 - std::pow(b1, float(step_)));
      const float vh = v_[p] / (1 - std::pow(b2, float(step_)));
      w_[p] -= lr * mh / (std::sqrt(vh) + 1e-8f);
    }
    training::StepStats s;
    s.loss = loss / (samples * b.batch_size);
    s.images_counted = b.batch_size;
    s.masked_keypoints = samples * b.batch_size;
    return s;
  }

  void Save(training::TrainingState* st) const override {
    using host::nn::HostTensor;
    st->model["toy.weight"] = HostTensor::F32({kParams}, {w_, w_ + kParams});
    st->model["toy.num_batches_tracked"] = HostTensor::I64({}, {count_});
    st->optimizer["adam.m.toy.weight"] = HostTensor::F32({kParams}, {m_, m_ + kParams});
    st->optimizer["adam.v.toy.weight"] = HostTensor::F32({kParams}, {v_, v_ + kParams});
    st->adam_step = step_;
  }

  void Load(const training::TrainingState& st) override {
    auto get = [&](const std::map<std::string, host::nn::HostTensor>& m, const std::string& k) {
      auto it = m.find(k);
      if (it == m.end() || it->second.f32.size() != size_t(kParams)) {
        throw IoError("toy model: tensor '" + k + "' missing or wrong size");
      }
      return it->second.f32;
    };
    auto w = get(st.model, "toy.weight"), m = get(st.optimizer, "adam.m.toy.weight"),
         v = get(st.optimizer, "adam.v.toy.weight");
    for (int p = 0; p < kParams; ++p) {
      w_[p] = w[p];
      m_[p] = m[p];
      v_[p] = v[p];
    }
    count_ = st.model.at("toy.num_batches_tracked").i64.at(0);
    step_ = st.adam_step;
  }

  const float* weights() const { return w_; }

 private:
  float w_[kParams] = {0.1f, -0.2f, 0.3f, 0.0f};
  float m_[kParams] = {0, 0, 0, 0};
  float v_[kParams] = {0, 0, 0, 0};
  long long step_ = 0;
  int64_t count_ = 0;
};

}  // namespace ness::test
