// SPDX-License-Identifier: MIT
// A small pickle interpreter that understands the opcodes NumPy's pickles use (protocols 2-5):
// object arrays of .npy files, np.save'd dicts of arrays (the authors' MegaDepth calibration
// files) and the IMC-PT pair dicts. Internal to libness.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "libness/src/io/npy.hpp"

namespace ness::io {

// The object array pickled in the data of a .npy file of dtype 'O': is_object, shape and
// objects are set (ParseNpy checks the element count against the header's shape).
NpyContent ParsePickledObjectArray(const std::string& bytes, const std::string& what);

// Parses the bytes of a pickle holding a dict of arrays: its numeric arrays by key, non-array
// values skipped. `what` names the source in error messages.
std::map<std::string, DecodedNpyArray> ParsePickledArrayDict(const std::string& bytes,
                                                             const std::string& what);

// One entry of a pickled dict keyed by pairs of integers, e.g. the IMC-PT pair file
// {(id1, id2): [bbox1, bbox2, vis1, vis2, n], ...}.
struct PickledPairEntry {
  long long first = 0, second = 0;
  std::vector<double> values;
};

// Parses a pickle of a dict with (int, int) tuple keys and numeric sequence values (list / tuple
// of numbers or NumPy scalars, or a numeric ndarray). Entries keep the pickle's order.
std::vector<PickledPairEntry> ParsePickledPairDict(const std::string& bytes,
                                                   const std::string& what);

}  // namespace ness::io
