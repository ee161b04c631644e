// SPDX-License-Identifier: MIT
// Program cache: building from source, the in-process map, and the atomic on-disk entries.
#include "host/program_cache.hpp"

#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "ness/error.hpp"
#include "ness/progress.hpp"

#include "base/io/atomic_file.hpp"
#include "host/cl/cl_error.hpp"
#include "host/util/sha256.hpp"

namespace ness::host {
namespace {

constexpr char kMagic[8] = {'N', 'E', 'S', 'S', 'P', 'R', 'G', '1'};
constexpr char kFormat[] = "ness-program-cache-v1";

std::string CacheKey(const cl::Device& device,
                     const KernelSource& source,
                     const std::string& options) {
  cl::Platform platform(device.getInfo<CL_DEVICE_PLATFORM>());
  std::string key = kFormat;
  for (const std::string& part : {source.sha256,
                                  options,
                                  device.getInfo<CL_DEVICE_NAME>(),
                                  device.getInfo<CL_DRIVER_VERSION>(),
                                  platform.getInfo<CL_PLATFORM_VERSION>()}) {
    key.push_back('\0');
    key += part;
  }
  return key;
}

void PutU64(std::string* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

bool GetU64(const std::string& in, size_t* pos, uint64_t* v) {
  if (in.size() < *pos + 8) return false;
  *v = 0;
  for (int i = 0; i < 8; ++i) *v |= uint64_t(static_cast<unsigned char>(in[*pos + i])) << (8 * i);
  *pos += 8;
  return true;
}

void LogCache(const std::string& message) { Warn("program cache: " + message); }

std::string DeviceName(const cl::Device& device) { return device.getInfo<CL_DEVICE_NAME>(); }

}  // namespace

cl::Program BuildFromSource(const cl::Context& context,
                            const cl::Device& device,
                            const KernelSource& source,
                            const std::string& options) {
  cl_int status = CL_SUCCESS;
  cl::Program program(context, source.text, false, &status);
  NESS_CL_CHECK(status, "clCreateProgramWithSource", source.name);
  status = program.build(std::vector<cl::Device>{device}, options.c_str());
  if (status != CL_SUCCESS) {
    const std::string log = ProgramBuildLog(program, device);
    std::ostringstream message;
    message << "OpenCL error " << ClErrorName(status) << " (" << status
            << ") in clBuildProgram: kernel file " << source.name << " (" << source.origin
            << ") with options '" << options << "' on " << DeviceName(device) << "\n"
            << log;
    throw BuildError(message.str(), status, source.name, options, log);
  }
  return program;
}

std::string ProgramBuildLog(const cl::Program& program, const cl::Device& device) {
  std::string log;
  program.getBuildInfo(device, CL_PROGRAM_BUILD_LOG, &log);
  return log;
}

ProgramCache::ProgramCache(std::string disk_dir) : disk_dir_(std::move(disk_dir)) {}

std::string ProgramCache::DefaultDiskDir() {
  if (const char* env = std::getenv("NESS_CL_CACHE_DIR"); env != nullptr && *env != '\0') {
    return std::string(env) == "off" ? "" : env;
  }
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg != nullptr && *xdg != '\0') {
    return std::string(xdg) + "/ness/opencl";
  }
  if (const char* home = std::getenv("HOME"); home != nullptr && *home != '\0') {
    return std::string(home) + "/.cache/ness/opencl";
  }
  return "";
}

std::string ProgramCache::DiskPath(const cl::Device& device,
                                   const KernelSource& source,
                                   const std::string& options) const {
  if (disk_dir_.empty()) return "";
  return disk_dir_ + "/" + Sha256Hex(CacheKey(device, source, options)) + ".bin";
}

ProgramCache::Stats ProgramCache::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

cl::Program ProgramCache::Get(const cl::Context& context,
                              const cl::Device& device,
                              const KernelSource& source,
                              const std::string& options) {
  std::lock_guard<std::mutex> lock(mutex_);
  const MemoryKey memory_key{context(), device(), source.sha256, options};
  if (auto it = memory_.find(memory_key); it != memory_.end()) {
    ++stats_.memory_hits;
    return it->second;
  }
  cl::Program program;
  if (!disk_dir_.empty()) {
    const std::string key = CacheKey(device, source, options);
    const std::string path = disk_dir_ + "/" + Sha256Hex(key) + ".bin";
    if (LoadFromDisk(context, device, key, path, options, &program)) {
      ++stats_.disk_hits;
    } else {
      // The one line a first run shows while the compiler works (about a minute for all
      // programs on a 2-core CPU); later runs load the cached binaries.
      static std::atomic<bool> announced{false};
      if (!announced.exchange(true)) {
        Warn("building the OpenCL programs for " + DeviceName(device) + " (first use; cached in " +
             disk_dir_ + ")");
      }
      program = BuildFromSource(context, device, source, options);
      ++stats_.compiled;
      StoreToDisk(program, key, path);
    }
  } else {
    program = BuildFromSource(context, device, source, options);
    ++stats_.compiled;
  }
  memory_.emplace(memory_key, program);
  return program;
}

bool ProgramCache::LoadFromDisk(const cl::Context& context,
                                const cl::Device& device,
                                const std::string& key,
                                const std::string& path,
                                const std::string& options,
                                cl::Program* program) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;  // a miss, not an error
  std::ostringstream buffer;
  buffer << in.rdbuf();
  const std::string data = buffer.str();
  auto reject = [&](const std::string& why) {
    ++stats_.disk_rejected;
    LogCache(path + " is unusable (" + why + "); rebuilding it");
    return false;
  };
  size_t pos = sizeof(kMagic);
  uint64_t key_len = 0;
  uint64_t bin_len = 0;
  if (data.size() < pos || data.compare(0, pos, kMagic, pos) != 0) return reject("bad magic");
  if (!GetU64(data, &pos, &key_len) || data.size() - pos < key_len) return reject("truncated key");
  if (data.compare(pos, key_len, key) != 0 || key_len != key.size()) return reject("key mismatch");
  pos += key_len;
  if (!GetU64(data, &pos, &bin_len) || data.size() - pos < bin_len + 64) return reject("truncated");
  const std::string binary = data.substr(pos, bin_len);
  if (data.compare(pos + bin_len, 64, Sha256Hex(binary)) != 0) return reject("checksum mismatch");

  cl::Program::Binaries binaries{std::vector<unsigned char>(binary.begin(), binary.end())};
  std::vector<cl_int> binary_status;
  cl_int status = CL_SUCCESS;
  cl::Program loaded(context, std::vector<cl::Device>{device}, binaries, &binary_status, &status);
  if (status != CL_SUCCESS)
    return reject(std::string("driver refused binary: ") + ClErrorName(status));
  status = loaded.build(std::vector<cl::Device>{device}, options.c_str());
  if (status != CL_SUCCESS)
    return reject(std::string("binary did not build: ") + ClErrorName(status));
  *program = loaded;
  return true;
}

void ProgramCache::StoreToDisk(const cl::Program& program,
                               const std::string& key,
                               const std::string& path) {
  std::vector<std::vector<unsigned char>> binaries;
  if (program.getInfo(CL_PROGRAM_BINARIES, &binaries) != CL_SUCCESS || binaries.size() != 1 ||
      binaries[0].empty()) {
    LogCache("driver returned no program binary; not caching " + path);
    return;
  }
  std::string data(kMagic, sizeof(kMagic));
  PutU64(&data, key.size());
  data += key;
  const std::string binary(binaries[0].begin(), binaries[0].end());
  PutU64(&data, binary.size());
  data += binary;
  data += Sha256Hex(binary);

  try {
    io::WriteFileAtomic(path, data);
  } catch (const IoError& e) {
    LogCache(std::string(e.what()) + "; continuing without the disk cache entry");
    return;
  }
  ++stats_.disk_writes;
}

}  // namespace ness::host
