// SPDX-License-Identifier: MIT
// Fuzzes the HDF5 readers. Even first byte: what `ness extract --resume` reads from an existing
// feature file (every image group, the settings list and each listed setting). Odd: the IMC-PT
// calibration reader (datasets R, T, K). The rest of the input is written to a file in the
// scratch folder and opened by path, as the commands do. (One HDF5 open per input: each costs a
// few milliseconds under ASan, mostly libhdf5's metadata cache, allocated and cleared per file.)
#include <hdf5.h>

#include <cstdint>

#include "fuzz/fuzz_util.hpp"
#include "libness/src/eval/pose/calibration_io.hpp"
#include "libness/src/io/hdf5_handle.hpp"
#include "libness/src/io/hdf5_util.hpp"
#include "libness/src/io/output_settings.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const bool calibration = data[0] % 2 == 1;
  const std::string path = ness::fuzz::WriteScratch("file.h5", data + 1, size - 1);
  if (calibration) {
    ness::fuzz::Parses([&] { (void)ness::pose_internal::ParseImcPtCalibration(path); });
    return 0;
  }
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  if (H5Fis_hdf5(path.c_str()) <= 0) return 0;
  const ness::io::Hdf5Handle h5(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  if (!h5.valid()) return 0;
  const hid_t file = h5.get();
  ness::fuzz::Parses([&] {
    (void)ness::io::Hdf5ImageGroups(file, path);
    const auto listed = ness::io::ReadStringAttribute(file, "ness_settings");
    if (listed) {
      for (const auto& key : ness::io::SplitKeys(*listed)) {
        (void)ness::io::ReadStringAttribute(file, key);
      }
    }
  });
  return 0;
}
