// SPDX-License-Identifier: MIT
// The conv tile search and the per-device JSON store of its winners (nn_tuning.hpp).
#include "host/launch/nn/nn_tuning.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>

#include "ness/error.hpp"
#include "ness/progress.hpp"

#include "base/io/atomic_file.hpp"
#include "host/launch/nn/conv3x3.hpp"

namespace ness::host::nn {

namespace {

constexpr const char* kFormat = "ness-nn-tiles-v1";

// The stored fields of NnTiles (all ints), by name.
struct Field {
  const char* name;
  int NnTiles::*member;
};
const Field kFields[] = {{"conv_owb", &NnTiles::conv_owb},
                         {"wino_min_channels", &NnTiles::wino_min_channels},
                         {"wino_m", &NnTiles::wino_m},
                         {"wino_train_m", &NnTiles::wino_train_m},
                         {"wino_tiles", &NnTiles::wino_tiles},
                         {"wino_pairs", &NnTiles::wino_pairs},
                         {"wino_bwdw_tiles", &NnTiles::wino_bwdw_tiles},
                         {"wino_bwdw_chunk_bytes", &NnTiles::wino_bwdw_chunk_bytes},
                         {"bwdw_icb", &NnTiles::bwdw_icb},
                         {"bwdw_min_items", &NnTiles::bwdw_min_items},
                         {"bwdw_chunk_bytes", &NnTiles::bwdw_chunk_bytes},
                         {"bwdw_max_partials", &NnTiles::bwdw_max_partials},
                         {"convt_owb", &NnTiles::convt_owb},
                         {"convt_bwd_owb", &NnTiles::convt_bwd_owb},
                         {"gpu_tile_w", &NnTiles::gpu_tile_w},
                         {"gpu_tile_h", &NnTiles::gpu_tile_h},
                         {"gpu_wpx", &NnTiles::gpu_wpx},
                         {"gpu_woc", &NnTiles::gpu_woc},
                         {"gpu_kc", &NnTiles::gpu_kc},
                         {"gpu_bwdw_pxg", &NnTiles::gpu_bwdw_pxg},
                         {"gpu_bwdw_spx", &NnTiles::gpu_bwdw_spx},
                         {"gpu_bwdw_kc", &NnTiles::gpu_bwdw_kc}};

// The parsed file, or an empty document when it is missing; throws IoError when unreadable.
nlohmann::json ReadFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return nlohmann::json::object();
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open the tuned-tiles file");
  nlohmann::json doc = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded() || !doc.is_object()) {
    throw IoError(path + ": not a JSON object (delete it or rerun `ness tune`)");
  }
  if (doc.value("format", std::string()) != kFormat) {
    throw IoError(path + ": format is not " + std::string(kFormat));
  }
  return doc;
}

}  // namespace

std::string TunedTilesPath(const std::string& cache_dir) {
  if (cache_dir.empty()) return "";
  return (std::filesystem::path(cache_dir) / "nn_tiles.json").string();
}

std::string TunedTilesKey(const DeviceInfo& device) {
  return device.name + " | " + device.driver_version;
}

bool LoadTunedTiles(const std::string& path, const DeviceInfo& device, NnTiles* tiles) {
  if (path.empty()) return false;
  try {
    const nlohmann::json doc = ReadFile(path);
    if (!doc.contains("devices") || !doc["devices"].is_object()) return false;
    const auto& devices = doc["devices"];
    const auto it = devices.find(TunedTilesKey(device));
    if (it == devices.end()) return false;
    const nlohmann::json& entry = *it;
    NnProfile profile;
    if (!entry.is_object() || !entry.contains("profile") || !entry["profile"].is_string() ||
        !ParseNnProfile(entry["profile"].get<std::string>(), &profile)) {
      throw IoError(path + ": entry '" + it.key() + "' has no valid \"profile\"");
    }
    NnTiles loaded = NnTiles::ForProfile(profile, NnIsaForDevice(device));
    for (const Field& f : kFields) {
      if (!entry.contains(f.name)) continue;
      const auto& v = entry[f.name];
      if (!v.is_number_integer() || v.get<long long>() < std::numeric_limits<int>::min() ||
          v.get<long long>() > std::numeric_limits<int>::max()) {
        throw IoError(path + ": entry '" + it.key() + "': \"" + f.name + "\" is not an int");
      }
      loaded.*f.member = v.get<int>();
    }
    std::string error;
    if (!loaded.Check(&error)) throw IoError(path + ": entry '" + it.key() + "': " + error);
    *tiles = loaded;
    return true;
  } catch (const Error& e) {
    Warn(std::string("ignoring tuned tiles: ") + e.what());
    return false;
  }
}

void StoreTunedTiles(const std::string& path,
                     const DeviceInfo& device,
                     const NnTiles& tiles,
                     const std::string& source) {
  if (path.empty()) throw IoError("StoreTunedTiles: no path (is the program cache off?)");
  std::string error;
  if (!tiles.Check(&error)) throw InvalidArgument("StoreTunedTiles: " + error);
  nlohmann::json doc;
  try {
    doc = ReadFile(path);
  } catch (const IoError&) {
    doc = nlohmann::json::object();  // an unreadable old file is replaced
  }
  doc["format"] = kFormat;
  if (!doc.contains("devices") || !doc["devices"].is_object())
    doc["devices"] = nlohmann::json::object();
  nlohmann::json entry = nlohmann::json::object();
  entry["profile"] = NnProfileName(tiles.profile);
  entry["source"] = source;
  for (const Field& f : kFields) entry[f.name] = tiles.*f.member;
  doc["devices"][TunedTilesKey(device)] = entry;

  io::WriteFileAtomic(path, doc.dump(2) + "\n");
}

bool TuneSearchOptions::Check(std::string* error) const {
  if (width < 4 || height < 4 || width > 8192 || height > 8192) {
    if (error) *error = "TuneSearchOptions: width and height must be in [4, 8192]";
    return false;
  }
  if (repeats < 1 || repeats > 100) {
    if (error) *error = "TuneSearchOptions: repeats must be in [1, 100]";
    return false;
  }
  if (!(budget_seconds >= 0 && budget_seconds <= 86400)) {
    if (error) *error = "TuneSearchOptions: budget_seconds must be in [0, 86400]";
    return false;
  }
  return true;
}

namespace {

// One conv layer's buffers for timing every pass.
struct Bench {
  int c, oc, h, w;
  Tensor<float> x, y, dx;
  DeviceArray<float> weights, bias, wf, wb, dw, db;
  Bench(Runtime& rt, int c_in, int c_out, int height, int width, std::mt19937& rng)
      : c(c_in),
        oc(c_out),
        h(height),
        w(width),
        x(rt.context(), rt.queue(), 1, c_in, height, width),
        y(rt.context(), rt.queue(), 1, c_out, height, width),
        dx(rt.context(), rt.queue(), 1, c_in, height, width),
        weights(rt.context(), size_t(c_in) * c_out * 9),
        bias(rt.context(), c_out),
        wf(rt.context(), Conv3x3PackedForwardCount(c_in, c_out)),
        wb(rt.context(), Conv3x3PackedBackwardCount(c_in, c_out)),
        dw(rt.context(), size_t(c_in) * c_out * 9),
        db(rt.context(), c_out) {
    std::uniform_real_distribution<float> d(-1.f, 1.f);
    auto fill = [&](size_t n) {
      std::vector<float> v(n);
      for (auto& e : v) e = d(rng);
      return v;
    };
    x.Upload(rt.queue(), fill(size_t(c) * h * w));
    weights.buffer().Write(rt.queue(), fill(weights.size()));
    bias.buffer().Write(rt.queue(), fill(bias.size()));
  }
};

enum Stage { kConv, kBwdWeights };

struct Measured {
  double ms = 0;
  std::vector<std::vector<float>> outputs;
};

// Runs every layer's passes of `stage` once; times the whole (enqueue + finish) in ms and, when
// `outputs` is set, downloads the results.
double RunOnce(NnContext& ctx,
               std::vector<Bench>& benches,
               Stage stage,
               std::vector<std::vector<float>>* outputs) {
  Runtime& rt = ctx.rt();
  double ms = 0;
  for (Bench& b : benches) {
    DeviceArray<float> scratch(rt.context(),
                               Conv3x3BackwardWeightsScratchCount(ctx, b.x.view(), b.oc));
    rt.Finish();
    const auto t0 = std::chrono::steady_clock::now();
    if (stage == kConv) {
      Conv3x3Forward(ctx, b.x.view(), b.wf.span(), b.bias.span(), b.y.view());
      Conv3x3BackwardData(ctx, b.y.view(), b.wb.span(), b.dx.view());
    } else {
      Conv3x3BackwardWeights(
          ctx, b.x.view(), b.y.view(), {b.dw.span(), b.db.span(), scratch.span()});
    }
    rt.Finish();
    ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!outputs) continue;
    if (stage == kConv) {
      outputs->push_back(b.y.Download(rt.queue()));
      outputs->push_back(b.dx.Download(rt.queue()));
    } else {
      outputs->push_back(b.dw.buffer().ToHost(rt.queue()));
    }
  }
  return ms;
}

// Outputs within 1e-4 of the reference's largest value, or (bit_exact) equal bit for bit.
bool Agrees(const Measured& got, const Measured& want, bool bit_exact) {
  for (size_t i = 0; i < want.outputs.size(); ++i) {
    if (bit_exact) {
      if (std::memcmp(got.outputs[i].data(),
                      want.outputs[i].data(),
                      want.outputs[i].size() * sizeof(float)) != 0)
        return false;
      continue;
    }
    double scale = 0, diff = 0;
    for (size_t e = 0; e < want.outputs[i].size(); ++e) {
      scale = std::max(scale, double(std::abs(want.outputs[i][e])));
      diff = std::max(diff, double(std::abs(got.outputs[i][e] - want.outputs[i][e])));
    }
    if (!(diff <= 1e-4 * std::max(scale, 1e-30))) return false;
  }
  return true;
}

std::string Describe(const NnTiles& t, Stage stage) {
  std::ostringstream s;
  if (t.profile == NnProfile::kCpu) {
    if (stage == kConv) {
      s << "conv_owb=" << t.conv_owb << " wino_min_channels=" << t.wino_min_channels
        << " wino_m=" << t.wino_m << " wino_tiles=" << t.wino_tiles
        << " wino_pairs=" << t.wino_pairs;
    } else {
      s << "bwdw_icb=" << t.bwdw_icb << " bwdw_min_items=" << t.bwdw_min_items
        << " bwdw_chunk_bytes=" << t.bwdw_chunk_bytes << " wino_bwdw_tiles=" << t.wino_bwdw_tiles
        << " wino_bwdw_chunk_bytes=" << t.wino_bwdw_chunk_bytes;
    }
  } else if (stage == kConv) {
    s << "gpu_tile=" << t.gpu_tile_w << "x" << t.gpu_tile_h << " gpu_wpx=" << t.gpu_wpx
      << " gpu_woc=" << t.gpu_woc << " gpu_kc=" << t.gpu_kc;
  } else {
    s << "gpu_bwdw_pxg=" << t.gpu_bwdw_pxg << " gpu_bwdw_spx=" << t.gpu_bwdw_spx
      << " gpu_bwdw_kc=" << t.gpu_bwdw_kc << " gpu_woc=" << t.gpu_woc
      << " bwdw_min_items=" << t.bwdw_min_items;
  }
  return s.str();
}

// bit_exact: only candidates that can give the defaults' outputs bit for bit are worth
// building (the other Winograd tile, wino_m, never does; Winograd off is listed all the same,
// and refused by the comparison).
std::vector<NnTiles> Candidates(const NnTiles& base, Stage stage, bool bit_exact) {
  std::vector<NnTiles> out;
  if (base.profile == NnProfile::kCpu) {
    // The direct kernels (layers below wino_min_channels), then Winograd's tiles, then
    // Winograd off, then (full search only) the other Winograd output tile with the same work
    // split. The bwd-weights stage keeps the wino_min_channels the conv stage chose.
    if (stage == kConv) {
      for (int owb : {4, 8, 12, 16}) {
        NnTiles t = base;
        t.conv_owb = owb;
        out.push_back(t);
      }
      for (int wr : {4, 6, 8})
        for (int pairs : {0, 1}) {
          NnTiles t = base;
          t.wino_tiles = wr;
          t.wino_pairs = pairs;
          out.push_back(t);
        }
      for (int min_channels : {0, 32}) {
        NnTiles t = base;
        t.wino_min_channels = min_channels;
        out.push_back(t);
      }
      if (!bit_exact) {
        NnTiles t = base;
        t.wino_m = base.wino_m == 4 ? 2 : 4;
        out.push_back(t);
      }
    } else {
      for (int icb : {1, 2, 4})
        for (int items : {48, 96, 192}) {
          NnTiles t = base;
          t.bwdw_icb = icb;
          t.bwdw_min_items = items;
          out.push_back(t);
        }
      for (int wrw : {4, 8})
        for (int bytes : {1 << 21, 1 << 23}) {
          NnTiles t = base;
          t.wino_bwdw_tiles = wrw;
          t.wino_bwdw_chunk_bytes = bytes;
          out.push_back(t);
        }
    }
    return out;
  }
  if (stage == kConv) {
    const int grid[][5] = {{32, 4, 4, 4, 8},
                           {16, 8, 2, 4, 8},
                           {32, 8, 4, 4, 16},
                           {64, 4, 8, 4, 8},
                           {32, 4, 4, 8, 8},
                           {16, 4, 2, 4, 16},
                           {64, 2, 4, 4, 16},
                           {32, 2, 2, 4, 4}};
    for (const auto& g : grid) {
      NnTiles t = base;
      t.gpu_tile_w = g[0];
      t.gpu_tile_h = g[1];
      t.gpu_wpx = g[2];
      t.gpu_woc = g[3];
      t.gpu_kc = g[4];
      out.push_back(t);
    }
  } else {
    const int grid[][3] = {{8, 4, 4}, {16, 2, 4}, {16, 4, 2}, {8, 4, 8}, {32, 2, 2}};
    for (const auto& g : grid)
      for (int items : {256, 1024, 4096}) {
        NnTiles t = base;
        t.gpu_bwdw_pxg = g[0];
        t.gpu_bwdw_spx = g[1];
        t.gpu_bwdw_kc = g[2];
        t.bwdw_min_items = items;
        out.push_back(t);
      }
  }
  return out;
}

}  // namespace

std::vector<std::string> SearchedTileValues(const NnTiles& tiles) {
  std::vector<std::string> out;
  for (Stage stage : {kConv, kBwdWeights}) {
    std::istringstream words(Describe(tiles, stage));
    for (std::string w; words >> w;)  // gpu_woc belongs to both GPU stages: listed once
      if (std::find(out.begin(), out.end(), w) == out.end()) out.push_back(w);
  }
  return out;
}

TuneSearchResult TuneConvTiles(Runtime& rt,
                               const TuneSearchOptions& options,
                               const std::function<void(const std::string&)>& progress) {
  std::string error;
  if (!options.Check(&error)) throw InvalidArgument(error);
  auto say = [&](TuneSearchResult& r, const std::string& line) {
    r.log.push_back(line);
    if (progress) progress(line);
  };
  std::mt19937 rng(12345);
  std::vector<Bench> benches;
  benches.emplace_back(rt, 16, 16, options.height, options.width, rng);
  benches.emplace_back(
      rt, 64, 64, std::max(1, options.height / 4), std::max(1, options.width / 4), rng);
  const NnTiles defaults = NnTiles::ForProfile(options.profile, options.isa);
  NnContext ctx(rt, defaults);
  const auto start = std::chrono::steady_clock::now();
  auto over_budget = [&] {
    return options.budget_seconds > 0 &&
           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >
               options.budget_seconds;
  };
  for (Bench& b : benches) {
    Conv3x3PackForwardWeights(ctx, b.weights.span(), b.c, b.oc, b.wf.span());
    Conv3x3PackBackwardWeights(ctx, b.weights.span(), b.c, b.oc, b.wb.span());
  }

  TuneSearchResult result;
  result.best = defaults;
  for (Stage stage : {kConv, kBwdWeights}) {
    if (stage == kBwdWeights && options.conv_stage_only) break;
    const char* what = stage == kConv ? "fwd+bwd-data" : "bwd-weights";
    // Entry 0 is the current best (the defaults at first). Each one runs once to build, warm
    // up and check its outputs; then all are timed round-robin, `repeats` rounds, keeping each
    // one's fastest round, so that co-tenant load hits every candidate alike.
    std::vector<NnTiles> list = {result.best};
    for (const NnTiles& c : Candidates(result.best, stage, options.bit_exact)) {
      if (Describe(c, stage) != Describe(result.best, stage)) list.push_back(c);
    }
    std::vector<Measured> reference(1);
    std::vector<double> best_ms(list.size(), std::numeric_limits<double>::infinity());
    std::vector<bool> ok(list.size(), true);
    for (size_t i = 0; i < list.size(); ++i) {
      if (i > 0 && over_budget()) {  // the rest are not built: out of time
        ok.resize(i);
        list.resize(i);
        break;
      }
      if (i > 0) ++result.candidates;
      try {
        ctx.set_tiles(list[i]);
        Measured m;
        RunOnce(ctx, benches, stage, &m.outputs);
        if (i == 0) {
          reference[0] = m;
        } else if (!Agrees(m, reference[0], options.bit_exact)) {
          ok[i] = false;
          ++result.rejected;
          say(result,
              std::string("  ") + what + " " + Describe(list[i], stage) +
                  ": rejected (outputs differ from the defaults)");
        }
      } catch (const Error& e) {
        if (i == 0) throw;
        ok[i] = false;
        ++result.rejected;
        say(result,
            std::string("  ") + what + " " + Describe(list[i], stage) + ": rejected (" + e.what() +
                ")");
      }
    }
    for (int r = 0; r < options.repeats; ++r) {
      for (size_t i = 0; i < list.size(); ++i) {
        if (!ok[i]) continue;
        ctx.set_tiles(list[i]);
        best_ms[i] = std::min(best_ms[i], RunOnce(ctx, benches, stage, nullptr));
      }
    }
    size_t win = 0;
    for (size_t i = 0; i < list.size(); ++i) {
      if (!ok[i]) continue;
      say(result,
          std::string(i == 0 ? "* " : "  ") + what + " " + Describe(list[i], stage) + ": " +
              std::to_string(best_ms[i]) + " ms");
      if (best_ms[i] < best_ms[win]) win = i;
    }
    result.default_ms += best_ms[0];
    result.best_ms += best_ms[win];
    result.best = list[win];
  }
  return result;
}

NnTiles AutoTuneTiles(Runtime& rt, const NnTiles& defaults, const std::string& path) {
  static std::mutex mutex;
  static std::set<std::string> tried;  // device keys tuned (or failed) in this process
  std::lock_guard<std::mutex> lock(mutex);
  const DeviceInfo& device = rt.info();
  NnTiles stored;
  if (LoadTunedTiles(path, device, &stored) && stored.profile == defaults.profile) return stored;
  if (!tried.insert(TunedTilesKey(device)).second) return defaults;
  try {
    Warn("tuning the U-Net kernels for " + device.name +
         " (once, a few seconds; NESS_TUNE=off skips it, `ness tune` searches longer)");
    TuneSearchOptions options;
    options.profile = defaults.profile;
    options.isa = NnIsaForDevice(device);
    options.repeats = 2;
    options.bit_exact = true;
    options.conv_stage_only = true;
    options.budget_seconds = 4;
    const TuneSearchResult result = TuneConvTiles(rt, options);
    StoreTunedTiles(path, device, result.best, "auto");
    return result.best;
  } catch (const std::exception& e) {
    Warn(std::string("automatic tune failed, using the default tiles: ") + e.what());
  }
  return defaults;
}

}  // namespace ness::host::nn
