// SPDX-License-Identifier: MIT
// Per-layer throughput of the U-Net kernels (kernels/nn) at 640 x 480, batch 1: every 3x3 conv
// shape of the paper's U-Net (docs/algorithm.md section 6) forward, backward-data and
// backward-weights, plus BN (train), max-pool and transposed conv. Counter GFLOPs = 2 * MACs /
// wall time of enqueue + finish; compare with the ~400 GFLOP/s fp32 peak (docs/engine.md
// section 1.1).
#include <benchmark/benchmark.h>

#include <chrono>
#include <memory>
#include <string>

#include "host/launch/launch_util.hpp"
#include "host/launch/nn/batchnorm.hpp"
#include "host/launch/nn/conv3x3.hpp"
#include "host/launch/nn/conv_transpose2x2.hpp"
#include "host/launch/nn/maxpool.hpp"
#include "host/runtime.hpp"

namespace {

using ness::host::nn::DeviceArray;
using ness::host::nn::NnContext;
using ness::host::nn::NnTiles;
using ness::host::nn::Tensor;

ness::host::Runtime& Rt() {
  static auto rt = ness::host::Runtime::Create(ness::DeviceOptions{});
  return *rt;
}

// The baseline of the same run: float16 FMA chains (8 per work-item), 2 FLOP per lane-FMA.
void BM_FmaPeak(benchmark::State& state) {
  auto& rt = Rt();
  const int items = 256, iters = 20000;
  ness::host::DeviceBuffer<float> out(rt.context(), size_t(items) * 16);
  cl::Kernel k = rt.GetKernel("common/fma_peak.cl", "fma_peak");
  ness::host::SetArgs(k, out, iters, 0.999f);
  ness::host::Launch(rt.queue(), k, cl::NDRange(items));
  rt.Finish();
  for (auto _ : state) {
    ness::host::Launch(rt.queue(), k, cl::NDRange(items));
    rt.Finish();
  }
  state.counters["GFLOPs"] = benchmark::Counter(2.0 * items * iters * 8 * 16 * 1e-9,
                                                benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_FmaPeak)->UseRealTime()->Unit(benchmark::kMillisecond);

// Times `run` (enqueue + finish) per iteration, and after each iteration the peak probe, so
// that "of_peak" = (layer GFLOP/s) / (peak GFLOP/s measured alongside) survives co-tenant
// load; "GFLOPs" is the layer's own rate. Manual time = the layer's time only.
template <typename Run>
void TimeAgainstPeak(benchmark::State& state, double flops, Run run) {
  auto& rt = Rt();
  const int items = 256, iters = 4000;
  static ness::host::DeviceBuffer<float> out(rt.context(), size_t(items) * 16);
  cl::Kernel peak = rt.GetKernel("common/fma_peak.cl", "fma_peak");
  ness::host::SetArgs(peak, out, iters, 0.999f);
  const double peak_flops = 2.0 * items * iters * 8 * 16;
  run();  // build + warm-up
  ness::host::Launch(rt.queue(), peak, cl::NDRange(items));
  rt.Finish();
  double layer_s = 0, peak_s = 0;
  for (auto _ : state) {
    auto t0 = std::chrono::steady_clock::now();
    run();
    rt.Finish();
    auto t1 = std::chrono::steady_clock::now();
    ness::host::Launch(rt.queue(), peak, cl::NDRange(items));
    rt.Finish();
    auto t2 = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(t1 - t0).count();
    layer_s += dt;
    peak_s += std::chrono::duration<double>(t2 - t1).count();
    state.SetIterationTime(dt);
  }
  const double n = double(state.iterations());
  state.counters["GFLOPs"] = flops * n / layer_s * 1e-9;
  state.counters["peak_GFLOPs"] = peak_flops * n / peak_s * 1e-9;
  state.counters["of_peak"] = (flops / layer_s) / (peak_flops / peak_s);
}

enum Pass { kForward = 0, kBackwardData = 1, kBackwardWeights = 2 };

// args: C, OC, H, W, pass, profile (0 = as chosen for the device / $NESS_NN_PROFILE, 1 = cpu,
// 2 = gpu).
// One conv pass of state.range(0..4) = C, OC, H, W, pass with the context's tiles.
void RunConv3x3(benchmark::State& state, NnContext& ctx) {
  auto& rt = ctx.rt();
  const int c = state.range(0), oc = state.range(1), h = state.range(2), w = state.range(3);
  const Pass pass = static_cast<Pass>(state.range(4));
  Tensor<float> x(rt.context(), rt.queue(), 1, c, h, w);
  Tensor<float> y(rt.context(), rt.queue(), 1, oc, h, w);
  DeviceArray<float> weights(rt.context(), size_t(c) * oc * 9), bias(rt.context(), oc);
  weights.buffer().Fill(rt.queue(), 0.01f);
  bias.buffer().Fill(rt.queue(), 0.0f);
  DeviceArray<float> packed(rt.context(),
                            pass == kBackwardData
                                ? ness::host::nn::Conv3x3PackedBackwardCount(c, oc)
                                : ness::host::nn::Conv3x3PackedForwardCount(c, oc));
  DeviceArray<float> scratch(rt.context(),
                             ness::host::nn::Conv3x3BackwardWeightsScratchCount(ctx, x.view(), oc));
  if (pass == kBackwardData) {
    ness::host::nn::Conv3x3PackBackwardWeights(ctx, weights.span(), c, oc, packed.span());
  } else {
    ness::host::nn::Conv3x3PackForwardWeights(ctx, weights.span(), c, oc, packed.span());
  }
  auto run = [&] {
    switch (pass) {
      case kForward:
        ness::host::nn::Conv3x3Forward(ctx, x.view(), packed.span(), bias.span(), y.view());
        break;
      case kBackwardData:
        ness::host::nn::Conv3x3BackwardData(ctx, y.view(), packed.span(), x.view());
        break;
      case kBackwardWeights:
        ness::host::nn::Conv3x3BackwardWeights(
            ctx, x.view(), y.view(), {weights.span(), bias.span(), scratch.span()});
        break;
    }
  };
  TimeAgainstPeak(state, 2.0 * h * w * c * oc * 9, run);
  static const char* kNames[] = {"fwd", "bwd_data", "bwd_weights"};
  state.SetLabel(std::string(kNames[pass]) + " " + std::to_string(c) + "->" + std::to_string(oc) +
                 " " + std::to_string(w) + "x" + std::to_string(h) + " " +
                 ness::host::nn::NnProfileName(ctx.tiles().profile));
}

void BM_Conv3x3(benchmark::State& state) {
  NnContext ctx(Rt());
  if (state.range(5) > 0) {
    ctx.set_tiles(NnTiles::ForProfile(state.range(5) == 2 ? ness::host::nn::NnProfile::kGpu
                                                          : ness::host::nn::NnProfile::kCpu));
  }
  RunConv3x3(state, ctx);
}

// Direct against Winograd in the CPU profile: args C, OC, H, W, pass, tiles per work-item
// (fwd / bwd-data) or per segment (bwd-weights); 0 = the direct kernel.
void BM_Conv3x3Winograd(benchmark::State& state) {
  NnContext ctx(Rt());
  NnTiles tiles = NnTiles::ForProfile(ness::host::nn::NnProfile::kCpu);
  tiles.wino_min_channels = state.range(5) > 0 ? 1 : 0;
  if (state.range(5) > 0) tiles.wino_tiles = tiles.wino_bwdw_tiles = int(state.range(5));
  ctx.set_tiles(tiles);
  RunConv3x3(state, ctx);
  state.SetLabel(state.range(5) > 0 ? "winograd" : "direct");
}

// The distinct 3x3 conv shapes of the U-Net at 640 x 480.
void ConvShapes(benchmark::internal::Benchmark* b) {
  const int shapes[][4] = {{3, 16, 480, 640},
                           {16, 16, 480, 640},
                           {16, 32, 240, 320},
                           {32, 32, 240, 320},
                           {32, 64, 120, 160},
                           {64, 64, 120, 160},
                           {64, 64, 60, 80},
                           {64, 64, 30, 40},
                           {128, 128, 60, 80},
                           {128, 64, 60, 80},
                           {128, 128, 120, 160},
                           {128, 64, 120, 160},
                           {96, 96, 240, 320},
                           {96, 64, 240, 320},
                           {80, 80, 480, 640},
                           {80, 1, 480, 640}};
  for (int pass = 0; pass < 3; ++pass)
    for (const auto& s : shapes) b->Args({s[0], s[1], s[2], s[3], pass, 0});
}
BENCHMARK(BM_Conv3x3)->Apply(ConvShapes)->UseManualTime()->Unit(benchmark::kMillisecond);

BENCHMARK(BM_Conv3x3Winograd)
    ->ArgsProduct({{80}, {80}, {480}, {640}, {0, 2}, {0, 3, 4, 5, 6, 8}})
    ->ArgsProduct({{96}, {96}, {240}, {320}, {0, 1, 2}, {0, 2, 4, 8}})
    ->ArgsProduct({{16, 32, 64, 128}, {64}, {120}, {160}, {0, 2}, {0, 4, 8}})
    ->ArgsProduct({{16}, {16, 32}, {480}, {640}, {0, 1, 2}, {0, 4}})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

// F(2x2, 3x3) against F(4x4, 3x3) in the CPU profile, from the device class's tiles: args C, OC,
// H, W, pass (fwd or bwd-data), wino_m, wino_tiles, wino_pairs.
void BM_Conv3x3WinogradTile(benchmark::State& state) {
  NnContext ctx(Rt());
  NnTiles tiles = NnTiles::ForProfile(ness::host::nn::NnProfile::kCpu,
                                      ness::host::nn::NnIsaForDevice(Rt().info()));
  tiles.wino_min_channels = 1;
  tiles.wino_m = tiles.wino_train_m = int(state.range(5));  // fwd and bwd-data alike
  tiles.wino_tiles = int(state.range(6));
  tiles.wino_pairs = int(state.range(7));
  ctx.set_tiles(tiles);
  RunConv3x3(state, ctx);
  state.SetLabel("F(" + std::to_string(tiles.wino_m) + "x" + std::to_string(tiles.wino_m) +
                 ") wr " + std::to_string(tiles.wino_tiles) + " pairs " +
                 std::to_string(tiles.wino_pairs));
}
BENCHMARK(BM_Conv3x3WinogradTile)
    ->ArgsProduct({{80}, {80}, {480}, {640}, {0}, {2, 4}, {2, 4, 6}, {0, 1}})
    ->ArgsProduct({{16, 32, 64, 128}, {64}, {120}, {160}, {0, 1}, {2, 4}, {2, 4}, {0, 1}})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

// Both kernel profiles of one source on the same device in the same run (on PoCL the GPU
// profile's __local tiles and barriers are expected to be far slower: docs/engine.md section 1.2).
BENCHMARK(BM_Conv3x3)
    ->Name("BM_Conv3x3Profiles")
    ->ArgsProduct({{32}, {32}, {60}, {80}, {0, 1, 2}, {1, 2}})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

// Tile sweep of the weight gradient: args C, OC, H, W, ICB (0: Winograd), minimum work-items,
// chunk bytes.
void BM_Conv3x3BwdWeightsTiles(benchmark::State& state) {
  auto& rt = Rt();
  NnContext ctx(rt);
  auto tiles = ctx.tiles();
  tiles.wino_min_channels = state.range(4) == 0 ? 1 : 0;
  if (state.range(4) > 0) tiles.bwdw_icb = state.range(4);
  tiles.bwdw_min_items = state.range(5);
  tiles.bwdw_chunk_bytes = tiles.wino_bwdw_chunk_bytes = state.range(6);
  ctx.set_tiles(tiles);
  const int c = state.range(0), oc = state.range(1), h = state.range(2), w = state.range(3);
  Tensor<float> x(rt.context(), rt.queue(), 1, c, h, w);
  Tensor<float> y(rt.context(), rt.queue(), 1, oc, h, w);
  DeviceArray<float> dw(rt.context(), size_t(c) * oc * 9), db(rt.context(), oc);
  DeviceArray<float> scratch(rt.context(),
                             ness::host::nn::Conv3x3BackwardWeightsScratchCount(ctx, x.view(), oc));
  auto run = [&] {
    ness::host::nn::Conv3x3BackwardWeights(
        ctx, x.view(), y.view(), {dw.span(), db.span(), scratch.span()});
  };
  TimeAgainstPeak(state, 2.0 * h * w * c * oc * 9, run);
}
BENCHMARK(BM_Conv3x3BwdWeightsTiles)
    ->ArgsProduct({{16}, {16}, {480}, {640}, {1, 2, 4}, {32, 96, 384}, {0, 1 << 20}})
    ->ArgsProduct({{64}, {64}, {120}, {160}, {1, 2, 4}, {32, 96, 384}, {0, 1 << 20}})
    ->ArgsProduct({{80}, {80}, {480}, {640}, {2}, {96}, {0, 1 << 19, 1 << 20, 1 << 21}})
    ->ArgsProduct({{16, 80}, {16, 80}, {480}, {640}, {0}, {8, 32, 96}, {0, 1 << 21, 1 << 23}})
    ->ArgsProduct({{96}, {96}, {240}, {320}, {0}, {8, 32, 96}, {0, 1 << 21, 1 << 23}})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

// BN (train, +ReLU) then max-pool at full resolution, 16 channels: memory-bound passes.
void BM_BatchNormReluPool(benchmark::State& state) {
  auto& rt = Rt();
  NnContext ctx(rt);
  const int c = state.range(0), h = state.range(1), w = state.range(2);
  Tensor<float> x(rt.context(), rt.queue(), 1, c, h, w), y(rt.context(), rt.queue(), 1, c, h, w);
  Tensor<float> p(rt.context(), rt.queue(), 1, c, h / 2, w / 2);
  DeviceArray<float> gamma(rt.context(), c), beta(rt.context(), c), rm(rt.context(), c),
      rv(rt.context(), c), saved(rt.context(), 2 * c),
      scratch(rt.context(), ness::host::nn::BatchNormScratchCount(x.view()));
  gamma.buffer().Fill(rt.queue(), 1.0f);
  beta.buffer().Fill(rt.queue(), 0.0f);
  ness::host::DeviceBuffer<uint8_t> am(rt.context(), ness::host::nn::MaxPoolArgmaxCount(p.view()));
  ness::host::nn::SpanView am_span{am.buffer(), 0, am.size(), ness::host::nn::Real::kFloat};
  ness::host::nn::BatchNormOptions options;
  options.relu = true;
  ness::host::nn::BatchNormSpans bn;
  bn.gamma = gamma.span();
  bn.beta = beta.span();
  bn.running_mean = rm.span();
  bn.running_var = rv.span();
  bn.saved = saved.span();
  bn.scratch = scratch.span();
  auto run = [&] {
    ness::host::nn::BatchNormTrainForward(ctx, x.view(), bn, y.view(), options);
    ness::host::nn::MaxPool2x2Forward(ctx, y.view(), p.view(), am_span);
  };
  run();
  rt.Finish();
  for (auto _ : state) {
    run();
    rt.Finish();
  }
  state.SetBytesProcessed(state.iterations() * int64_t(h) * w * c * 4 * 4);
}
BENCHMARK(BM_BatchNormReluPool)
    ->Args({16, 480, 640})
    ->Args({64, 120, 160})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// Transposed conv 2x2 (input size given), forward / bwd-data / bwd-weights.
void BM_ConvTranspose2x2(benchmark::State& state) {
  auto& rt = Rt();
  NnContext ctx(rt);
  const int c = state.range(0), oc = state.range(1), h = state.range(2), w = state.range(3);
  const Pass pass = static_cast<Pass>(state.range(4));
  Tensor<float> x(rt.context(), rt.queue(), 1, c, h, w);
  Tensor<float> y(rt.context(), rt.queue(), 1, oc, 2 * h, 2 * w);
  DeviceArray<float> weights(rt.context(), size_t(c) * oc * 4), bias(rt.context(), oc);
  DeviceArray<float> packed(rt.context(),
                            ness::host::nn::ConvTranspose2x2PackedForwardCount(c, oc));
  DeviceArray<float> scratch(
      rt.context(), ness::host::nn::ConvTranspose2x2BackwardWeightsScratchCount(ctx, x.view(), oc));
  auto run = [&] {
    if (pass == kForward) {
      ness::host::nn::ConvTranspose2x2Forward(ctx, x.view(), packed.span(), bias.span(), y.view());
    } else if (pass == kBackwardData) {
      ness::host::nn::ConvTranspose2x2BackwardData(ctx, y.view(), packed.span(), x.view());
    } else {
      ness::host::nn::ConvTranspose2x2BackwardWeights(
          ctx, x.view(), y.view(), {weights.span(), bias.span(), scratch.span()});
    }
  };
  TimeAgainstPeak(state, 2.0 * h * w * c * oc * 4, run);
}
BENCHMARK(BM_ConvTranspose2x2)
    ->Args({64, 64, 240, 320, 0})
    ->Args({64, 64, 240, 320, 1})
    ->Args({64, 64, 240, 320, 2})
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
