// SPDX-License-Identifier: MIT
// The double-precision U-Net reference: a tiny tape of naive loops (conv 3x3, BatchNorm, ReLU,
// max-pool, transposed conv, concat, clamp), each with its hand-written backward.
#include "tests/reference/unet_reference.hpp"

#include <cmath>
#include <functional>
#include <limits>

namespace ness::reference {

using host::nn::HostTensor;
using host::nn::TensorFile;
using host::nn::UNetArch;

namespace {

// One tape: node values and gradients; ops append a backward closure.
struct Tape {
  std::vector<Nchw> value, grad;
  std::vector<std::function<void()>> backward;
  int Add(Nchw v) {
    value.push_back(std::move(v));
    grad.emplace_back();
    return static_cast<int>(value.size()) - 1;
  }
  Nchw& G(int id) {
    if (grad[id].v.empty()) grad[id] = Nchw(value[id].n, value[id].c, value[id].h, value[id].w);
    return grad[id];
  }
};

}  // namespace

UNetReference::UNetReference(const UNetArch& arch, const TensorFile& weights) : arch_(arch) {
  host::nn::ValidateWeights(arch, weights, "reference weights");
  for (const auto& [name, t] : weights.tensors) {
    if (t.dtype == host::nn::DType::kI64) {
      batches[name] = t.i64.at(0);
    } else {
      params[name].assign(t.f32.begin(), t.f32.end());
    }
  }
}

namespace {

struct Net {
  Tape tape;
  std::map<std::string, std::vector<double>>& p;
  std::map<std::string, std::vector<double>>& g;
  std::map<std::string, long long>& batches;
  bool training;

  int Conv(int xi, const std::string& prefix) {
    const Nchw& x = tape.value[xi];
    const auto& w = p.at(prefix + ".weight");
    const auto& b = p.at(prefix + ".bias");
    const int oc_n = static_cast<int>(b.size());
    Nchw y(x.n, oc_n, x.h, x.w);
    for (int n = 0; n < x.n; ++n)
      for (int oc = 0; oc < oc_n; ++oc)
        for (int yy = 0; yy < x.h; ++yy)
          for (int xx = 0; xx < x.w; ++xx) {
            double s = b[oc];
            for (int c = 0; c < x.c; ++c)
              for (int ky = 0; ky < 3; ++ky)
                for (int kx = 0; kx < 3; ++kx) {
                  const int sy = yy + ky - 1, sx = xx + kx - 1;
                  if (sy < 0 || sy >= x.h || sx < 0 || sx >= x.w) continue;
                  s += w[((size_t(oc) * x.c + c) * 3 + ky) * 3 + kx] * x.at(n, c, sy, sx);
                }
            y.at(n, oc, yy, xx) = s;
          }
    const int yi = tape.Add(std::move(y));
    tape.backward.push_back([this, xi, yi, prefix, oc_n]() {
      const Nchw& x = tape.value[xi];
      const Nchw& dy = tape.G(yi);
      Nchw& dx = tape.G(xi);
      const auto& w = p.at(prefix + ".weight");
      auto& dw = g[prefix + ".weight"];
      auto& db = g[prefix + ".bias"];
      for (int n = 0; n < x.n; ++n)
        for (int oc = 0; oc < oc_n; ++oc)
          for (int yy = 0; yy < x.h; ++yy)
            for (int xx = 0; xx < x.w; ++xx) {
              const double d = dy.at(n, oc, yy, xx);
              db[oc] += d;
              for (int c = 0; c < x.c; ++c)
                for (int ky = 0; ky < 3; ++ky)
                  for (int kx = 0; kx < 3; ++kx) {
                    const int sy = yy + ky - 1, sx = xx + kx - 1;
                    if (sy < 0 || sy >= x.h || sx < 0 || sx >= x.w) continue;
                    const size_t wi = ((size_t(oc) * x.c + c) * 3 + ky) * 3 + kx;
                    dw[wi] += d * x.at(n, c, sy, sx);
                    dx.at(n, c, sy, sx) += d * w[wi];
                  }
            }
    });
    return yi;
  }

  // BatchNorm2d followed by ReLU.
  int BnRelu(int xi, const std::string& prefix) {
    const Nchw& x = tape.value[xi];
    const auto& gamma = p.at(prefix + ".weight");
    const auto& beta = p.at(prefix + ".bias");
    auto& rm = p.at(prefix + ".running_mean");
    auto& rv = p.at(prefix + ".running_var");
    const double eps = 1e-5, momentum = 0.1;
    const double count = double(x.n) * x.h * x.w;
    std::vector<double> mean(x.c), invstd(x.c);
    for (int c = 0; c < x.c; ++c) {
      if (training) {
        double s = 0;
        for (int n = 0; n < x.n; ++n)
          for (int i = 0; i < x.h * x.w; ++i) s += x.at(n, c, i / x.w, i % x.w);
        const double m = s / count;
        double s2 = 0;
        for (int n = 0; n < x.n; ++n)
          for (int i = 0; i < x.h * x.w; ++i) {
            const double dd = x.at(n, c, i / x.w, i % x.w) - m;
            s2 += dd * dd;
          }
        const double var = s2 / count;
        mean[c] = m;
        invstd[c] = 1.0 / std::sqrt(var + eps);
        rm[c] = (1 - momentum) * rm[c] + momentum * m;
        rv[c] = (1 - momentum) * rv[c] + momentum * s2 / (count - 1);
      } else {
        mean[c] = rm[c];
        invstd[c] = 1.0 / std::sqrt(rv[c] + eps);
      }
    }
    if (training) ++batches[prefix + ".num_batches_tracked"];
    Nchw pre(x.n, x.c, x.h, x.w), y(x.n, x.c, x.h, x.w);
    for (int n = 0; n < x.n; ++n)
      for (int c = 0; c < x.c; ++c)
        for (int i = 0; i < x.h * x.w; ++i) {
          const int yy = i / x.w, xx = i % x.w;
          const double v = gamma[c] * (x.at(n, c, yy, xx) - mean[c]) * invstd[c] + beta[c];
          pre.at(n, c, yy, xx) = v;
          y.at(n, c, yy, xx) = v > 0 ? v : 0;
        }
    const int yi = tape.Add(std::move(y));
    auto pre_ptr = std::make_shared<Nchw>(std::move(pre));
    tape.backward.push_back([this, xi, yi, prefix, mean, invstd, pre_ptr]() {
      const Nchw& x = tape.value[xi];
      const Nchw& dy = tape.G(yi);
      Nchw& dx = tape.G(xi);
      const auto& gamma = p.at(prefix + ".weight");
      auto& dg = g[prefix + ".weight"];
      auto& dbeta = g[prefix + ".bias"];
      const double count = double(x.n) * x.h * x.w;
      for (int c = 0; c < x.c; ++c) {
        // dpre = relu'(pre) * dy; xhat = (x - mean) * invstd.
        double sum_d = 0, sum_dx = 0;
        for (int n = 0; n < x.n; ++n)
          for (int i = 0; i < x.h * x.w; ++i) {
            const int yy = i / x.w, xx = i % x.w;
            const double d = pre_ptr->at(n, c, yy, xx) > 0 ? dy.at(n, c, yy, xx) : 0.0;
            const double xhat = (x.at(n, c, yy, xx) - mean[c]) * invstd[c];
            sum_d += d;
            sum_dx += d * xhat;
          }
        dg[c] += sum_dx;
        dbeta[c] += sum_d;
        for (int n = 0; n < x.n; ++n)
          for (int i = 0; i < x.h * x.w; ++i) {
            const int yy = i / x.w, xx = i % x.w;
            const double d = pre_ptr->at(n, c, yy, xx) > 0 ? dy.at(n, c, yy, xx) : 0.0;
            const double xhat = (x.at(n, c, yy, xx) - mean[c]) * invstd[c];
            dx.at(n, c, yy, xx) +=
                gamma[c] * invstd[c] * (d - sum_d / count - xhat * sum_dx / count);
          }
      }
    });
    return yi;
  }

  int MaxPool(int xi) {
    const Nchw& x = tape.value[xi];
    Nchw y(x.n, x.c, x.h / 2, x.w / 2);
    std::vector<int> arg(y.v.size());
    for (int n = 0; n < x.n; ++n)
      for (int c = 0; c < x.c; ++c)
        for (int yy = 0; yy < y.h; ++yy)
          for (int xx = 0; xx < y.w; ++xx) {
            double best = -std::numeric_limits<double>::infinity();
            int bi = 0;
            for (int k = 0; k < 4; ++k) {  // (0,0), (0,1), (1,0), (1,1): first maximum wins
              const double v = x.at(n, c, 2 * yy + k / 2, 2 * xx + k % 2);
              if (v > best) {
                best = v;
                bi = k;
              }
            }
            y.at(n, c, yy, xx) = best;
            arg[((size_t(n) * y.c + c) * y.h + yy) * y.w + xx] = bi;
          }
    const int yi = tape.Add(std::move(y));
    tape.backward.push_back([this, xi, yi, arg]() {
      const Nchw& dy = tape.G(yi);
      Nchw& dx = tape.G(xi);
      for (int n = 0; n < dy.n; ++n)
        for (int c = 0; c < dy.c; ++c)
          for (int yy = 0; yy < dy.h; ++yy)
            for (int xx = 0; xx < dy.w; ++xx) {
              const int k = arg[((size_t(n) * dy.c + c) * dy.h + yy) * dy.w + xx];
              dx.at(n, c, 2 * yy + k / 2, 2 * xx + k % 2) += dy.at(n, c, yy, xx);
            }
    });
    return yi;
  }

  // ConvTranspose2d(k=2, s=2), weight [in][out][2][2].
  int ConvT(int xi, const std::string& prefix) {
    const Nchw& x = tape.value[xi];
    const auto& w = p.at(prefix + ".weight");
    const auto& b = p.at(prefix + ".bias");
    const int oc_n = static_cast<int>(b.size());
    Nchw y(x.n, oc_n, 2 * x.h, 2 * x.w);
    for (int n = 0; n < x.n; ++n)
      for (int oc = 0; oc < oc_n; ++oc)
        for (int yy = 0; yy < y.h; ++yy)
          for (int xx = 0; xx < y.w; ++xx) {
            double s = b[oc];
            for (int c = 0; c < x.c; ++c)
              s += x.at(n, c, yy / 2, xx / 2) *
                   w[((size_t(c) * oc_n + oc) * 2 + yy % 2) * 2 + xx % 2];
            y.at(n, oc, yy, xx) = s;
          }
    const int yi = tape.Add(std::move(y));
    tape.backward.push_back([this, xi, yi, prefix, oc_n]() {
      const Nchw& x = tape.value[xi];
      const Nchw& dy = tape.G(yi);
      Nchw& dx = tape.G(xi);
      const auto& w = p.at(prefix + ".weight");
      auto& dw = g[prefix + ".weight"];
      auto& db = g[prefix + ".bias"];
      for (int n = 0; n < x.n; ++n)
        for (int oc = 0; oc < oc_n; ++oc)
          for (int yy = 0; yy < dy.h; ++yy)
            for (int xx = 0; xx < dy.w; ++xx) {
              const double d = dy.at(n, oc, yy, xx);
              db[oc] += d;
              for (int c = 0; c < x.c; ++c) {
                const size_t wi = ((size_t(c) * oc_n + oc) * 2 + yy % 2) * 2 + xx % 2;
                dw[wi] += d * x.at(n, c, yy / 2, xx / 2);
                dx.at(n, c, yy / 2, xx / 2) += d * w[wi];
              }
            }
    });
    return yi;
  }

  int Concat(int ai, int bi) {
    const Nchw& a = tape.value[ai];
    const Nchw& b = tape.value[bi];
    Nchw y(a.n, a.c + b.c, a.h, a.w);
    for (int n = 0; n < a.n; ++n)
      for (int c = 0; c < y.c; ++c)
        for (int i = 0; i < a.h * a.w; ++i)
          y.at(n, c, i / a.w, i % a.w) =
              c < a.c ? a.at(n, c, i / a.w, i % a.w) : b.at(n, c - a.c, i / a.w, i % a.w);
    const int yi = tape.Add(std::move(y));
    tape.backward.push_back([this, ai, bi, yi]() {
      const Nchw& dy = tape.G(yi);
      Nchw& da = tape.G(ai);
      Nchw& db = tape.G(bi);
      for (int n = 0; n < dy.n; ++n)
        for (int c = 0; c < dy.c; ++c)
          for (int i = 0; i < dy.h * dy.w; ++i) {
            const double d = dy.at(n, c, i / dy.w, i % dy.w);
            if (c < da.c)
              da.at(n, c, i / dy.w, i % dy.w) += d;
            else
              db.at(n, c - da.c, i / dy.w, i % dy.w) += d;
          }
    });
    return yi;
  }

  int Clamp(int xi, double lo, double hi) {
    Nchw y = tape.value[xi];
    for (double& v : y.v) v = std::min(std::max(v, lo), hi);
    const int yi = tape.Add(std::move(y));
    tape.backward.push_back([this, xi, yi, lo, hi]() {
      const Nchw& x = tape.value[xi];
      const Nchw& dy = tape.G(yi);
      Nchw& dx = tape.G(xi);
      for (size_t i = 0; i < x.v.size(); ++i)
        if (x.v[i] >= lo && x.v[i] <= hi) dx.v[i] += dy.v[i];
    });
    return yi;
  }
};

}  // namespace

Nchw UNetReference::Forward(const Nchw& x, bool training) {
  auto net = std::make_shared<Net>(Net{Tape{}, params, grads, batches, training});
  const UNetArch& a = arch_;
  const int L = a.levels();
  std::vector<int> skip(L);
  int h = net->tape.Add(x);
  h = net->Conv(h, "unet.down_layers.0.0.0");
  h = net->Conv(h, "unet.down_layers.0.1.0");
  skip[0] = h;
  for (int l = 1; l < L; ++l) {
    const std::string p = "unet.down_layers." + std::to_string(l);
    h = net->BnRelu(h, p + ".0");
    h = net->MaxPool(h);
    h = net->Conv(h, p + ".3.0");
    h = net->Conv(h, p + ".4.0");
    skip[l] = h;
  }
  for (int i = 0; i + 1 < L; ++i) {
    const std::string p = "unet.up_layers." + std::to_string(i);
    h = net->BnRelu(h, p + ".up_conv.0");
    h = net->ConvT(h, p + ".up_conv.2");
    h = net->Concat(h, skip[L - 2 - i]);
    h = net->Conv(h, p + ".conv.0.0");
    h = net->Conv(h, p + ".conv.1.0");
  }
  h = net->Clamp(h, a.min_output, a.max_output);
  Nchw out = net->tape.value[h];
  if (training) tape_ = net;
  return out;
}

void UNetReference::Backward(const Nchw& d_output) {
  Net& net = *static_cast<Net*>(tape_.get());
  grads.clear();
  for (const auto& spec : host::nn::ParamSpecs(arch_))
    if (spec.trainable()) grads[spec.name].assign(params.at(spec.name).size(), 0.0);
  const int last = static_cast<int>(net.tape.value.size()) - 1;
  net.tape.G(last) = d_output;
  for (auto it = net.tape.backward.rbegin(); it != net.tape.backward.rend(); ++it) (*it)();
  tape_.reset();
}

double UNetReference::Sample(const Nchw& map, int n, double x, double y) {
  const double u = x - 0.5, v = y - 0.5;
  const int i0 = static_cast<int>(std::floor(u)), j0 = static_cast<int>(std::floor(v));
  const double fx = u - i0, fy = v - j0;
  double s = 0;
  for (int dj = 0; dj < 2; ++dj)
    for (int di = 0; di < 2; ++di) {
      const int i = i0 + di, j = j0 + dj;
      if (i < 0 || i >= map.w || j < 0 || j >= map.h) continue;
      s += (di ? fx : 1 - fx) * (dj ? fy : 1 - fy) * map.at(n, 0, j, i);
    }
  return s;
}

double UNetReference::Loss(const Nchw& map,
                           const std::vector<double>& keypoints,
                           const std::vector<double>& targets,
                           const std::vector<double>& mask,
                           int k,
                           Nchw* dmap) {
  *dmap = Nchw(map.n, 1, map.h, map.w);
  std::vector<double> per_image(map.n, 0.0), msum(map.n, 0.0);
  int counted = 0;
  for (int n = 0; n < map.n; ++n) {
    for (int i = 0; i < k; ++i) msum[n] += mask[size_t(n) * k + i];
    if (msum[n] > 0) ++counted;
  }
  double loss = 0;
  for (int n = 0; n < map.n; ++n) {
    if (msum[n] <= 0) continue;
    for (int i = 0; i < k; ++i) {
      const size_t idx = size_t(n) * k + i;
      const double x = keypoints[2 * idx], y = keypoints[2 * idx + 1];
      const double r = Sample(map, n, x, y) - targets[idx];
      loss += 0.5 * mask[idx] * r * r / msum[n] / counted;
      const double dv = mask[idx] * r / msum[n] / counted;
      // Transposed bilinear sampling.
      const double u = x - 0.5, v = y - 0.5;
      const int i0 = static_cast<int>(std::floor(u)), j0 = static_cast<int>(std::floor(v));
      const double fx = u - i0, fy = v - j0;
      for (int dj = 0; dj < 2; ++dj)
        for (int di = 0; di < 2; ++di) {
          const int ii = i0 + di, jj = j0 + dj;
          if (ii < 0 || ii >= map.w || jj < 0 || jj >= map.h) continue;
          dmap->at(n, 0, jj, ii) += (di ? fx : 1 - fx) * (dj ? fy : 1 - fy) * dv;
        }
    }
  }
  return loss;
}

void UNetReference::AdamStep(double lr, double beta1, double beta2, double eps) {
  ++step_;
  const double bc1 = 1 - std::pow(beta1, double(step_));
  const double bc2 = 1 - std::pow(beta2, double(step_));
  for (auto& [name, gvec] : grads) {
    auto& pvec = params.at(name);
    auto& m = adam_m_[name];
    auto& v = adam_v_[name];
    m.resize(gvec.size(), 0.0);
    v.resize(gvec.size(), 0.0);
    for (size_t i = 0; i < gvec.size(); ++i) {
      m[i] = beta1 * m[i] + (1 - beta1) * gvec[i];
      v[i] = beta2 * v[i] + (1 - beta2) * gvec[i] * gvec[i];
      pvec[i] -= lr / bc1 * m[i] / (std::sqrt(v[i]) / std::sqrt(bc2) + eps);
    }
  }
}

TensorFile UNetReference::ToFile() const {
  TensorFile f;
  for (const auto& spec : host::nn::ParamSpecs(arch_)) {
    if (spec.is_float()) {
      const auto& v = params.at(spec.name);
      f.tensors[spec.name] = HostTensor::F32(spec.shape, std::vector<float>(v.begin(), v.end()));
    } else {
      f.tensors[spec.name] = HostTensor::I64({}, {batches.at(spec.name)});
    }
  }
  return f;
}

}  // namespace ness::reference
