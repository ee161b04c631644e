// SPDX-License-Identifier: MIT
// Internal: reads NumPy .npy files holding either a numeric array ('<f8', '<f4', '<i4', '<i8')
// or a pickled object (np.save of a dict, as the authors' MegaDepth calibration files), through
// a small pickle interpreter that understands the opcodes NumPy's pickles use (protocols 2-5).
#pragma once

#include <map>
#include <string>
#include <vector>

namespace ness::pose_internal {

struct NpyArray {
  std::vector<int> shape;
  std::vector<double> data;  // row-major (C order), converted to double
};

// A numeric .npy file. Throws IoError naming the file on any problem.
NpyArray ReadNpyArray(const std::string& path);

// The numeric arrays inside a pickled dict saved by np.save (allow_pickle), by key; non-array
// values are skipped. Throws IoError naming the file on any problem.
std::map<std::string, NpyArray> ReadNpyPickledDict(const std::string& path);

// Parses the bytes of a pickle holding a dict of arrays (the same as above, for an in-memory
// pickle). `what` names the source in error messages.
std::map<std::string, NpyArray> ParsePickledArrayDict(const std::string& bytes,
                                                      const std::string& what);

}  // namespace ness::pose_internal
