// SPDX-License-Identifier: MIT
// Internal: reads NumPy .npy files (numeric, string and object arrays; np.save'd pickled dicts, as
// the authors' MegaDepth calibration files) through a small pickle interpreter that understands
// the opcodes NumPy's pickles use (protocols 2-5), and .npz archives (zip, stored or deflated).
#pragma once

#include <map>
#include <string>
#include <vector>

namespace ness::pose_internal {

struct NpyArray {
  std::vector<int> shape;
  std::vector<double> data;          // numeric dtypes, row-major (C order), converted to double
  std::vector<std::string> strings;  // string dtypes ('<U', '|S'), UTF-8, C order
};

// One element of an object array (dtype 'O'): None, a number, a string or a numeric array.
struct NpyValue {
  enum Kind { kNone, kNumber, kString, kArray, kOther };
  Kind kind = kNone;
  double number = 0;
  std::string text;
  NpyArray array;
};

// The content of one .npy file: a numeric / string array, or an object array.
struct NpyContent {
  bool is_object = false;
  NpyArray array;                 // !is_object
  std::vector<int> shape;         // is_object: shape of the object array
  std::vector<NpyValue> objects;  // is_object: elements in C order
};

// Parses the bytes of a .npy file; `what` names the source in error messages. Throws IoError.
NpyContent ParseNpy(const std::string& bytes, const std::string& what);

// A numeric .npy file. Throws IoError naming the file on any problem.
NpyArray ReadNpyArray(const std::string& path);

// The numeric arrays inside a pickled dict saved by np.save (allow_pickle), by key; non-array
// values are skipped. Throws IoError naming the file on any problem.
std::map<std::string, NpyArray> ReadNpyPickledDict(const std::string& path);

// Parses the bytes of a pickle holding a dict of arrays (the same as above, for an in-memory
// pickle). `what` names the source in error messages.
std::map<std::string, NpyArray> ParsePickledArrayDict(const std::string& bytes,
                                                      const std::string& what);

// The entries of a .npz archive (np.savez / np.savez_compressed: a zip of .npy files, stored or
// deflated), by name without ".npy", as raw .npy bytes (parse them with ParseNpy). CRC-checked.
// Throws IoError naming the file (and the entry) on any problem.
std::map<std::string, std::string> ReadNpzEntries(const std::string& path);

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

}  // namespace ness::pose_internal
