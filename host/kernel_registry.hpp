// SPDX-License-Identifier: MIT
// The OpenCL C sources of kernels/, embedded into the binary at build time by
// cmake/EmbedKernels.cmake (name relative to kernels/, text, SHA-256 of the text), or read from a
// source tree at run time for kernel development (DeviceOptions::kernel_dir / $NESS_KERNEL_DIR).
// A line `#include "family/file.clh"` is replaced by that file's text (recursively, each file
// once), so programs build the same from embedded text and from disk.
#pragma once

#include <string>
#include <vector>

namespace ness::host {

struct EmbeddedKernelFile {
  const char* name;    // "detector/shi_tomasi.cl"
  const char* sha256;  // of the text, computed by CMake
  int length;          // bytes
  const char* text;
};

extern const EmbeddedKernelFile kEmbeddedKernelFiles[];
extern const int kNumEmbeddedKernelFiles;

struct KernelSource {
  std::string name;    // the requested .cl file
  std::string text;    // kProgramPrelude, then the file with includes resolved
  std::string sha256;  // of `text`
  std::string origin;  // "embedded" or the directory it was read from
};

// Names of every embedded program file (*.cl; *.clh headers excluded), sorted.
std::vector<std::string> ListKernelPrograms();

// The text every program starts with. Clang (PoCL's compiler, and most LLVM-based ones) warns on
// targets without AVX-512 that the 16-wide vector arguments of its own builtins "change the ABI"
// (-Wpsabi): about 270 such warnings on an AVX2 CPU, none of them about these kernels, whose
// calls are all inlined (docs/engine.md section 7). Other compilers ignore an unknown pragma;
// #line keeps the line numbers of build errors those of the file.
inline constexpr const char* kProgramPrelude =
    "#pragma clang diagnostic ignored \"-Wpsabi\"\n#line 1\n";

// The text of one file, includes resolved. kernel_dir empty: $NESS_KERNEL_DIR if set, else the
// embedded copy. Throws IoError naming the file when it does not exist or cannot be read.
KernelSource LoadKernelSource(const std::string& name, const std::string& kernel_dir = "");

// The embedded (unresolved) entry of a file, or nullptr.
const EmbeddedKernelFile* FindEmbeddedKernel(const std::string& name);

}  // namespace ness::host
