// SPDX-License-Identifier: MIT
// Small helpers on the HDF5 C API for the feature and matches files: dtypes, string attributes, the
// image groups of a file, and the reason of the last HDF5 failure (its error stack, which HDF5
// would otherwise print to stderr). Internal to libness.
#pragma once

#include <hdf5.h>

#include <optional>
#include <set>
#include <string>

namespace ness::io {

// HDF5 file and native memory types of a NumPy dtype string ("<f4", "<i8", "|u1").
hid_t Hdf5FileType(const std::string& descr);
hid_t Hdf5NativeType(const std::string& descr);

// "a/b" for every group of `file` holding a dataset named `leaf` ("matches0"). Throws IoError
// "<path>: cannot list the <what> of the HDF5 file ..." when the file cannot be walked.
std::set<std::string> Hdf5GroupsHolding(hid_t file,
                                        const std::string& path,
                                        const std::string& leaf,
                                        const std::string& what);
// "a/b.jpg" for every group of `file` holding a `keypoints` dataset. Throws IoError naming
// `path` when the file cannot be walked (a damaged object header or link table): a resumed
// file must list every image it holds.
std::set<std::string> Hdf5ImageGroups(hid_t file, const std::string& path);

// A fixed-length string attribute of `object`; nullopt when absent or not a string.
std::optional<std::string> ReadStringAttribute(hid_t object, const std::string& name);
// Replaces the attribute. Throws IoError naming `file` and the reason.
void WriteStringAttribute(hid_t object,
                          const std::string& name,
                          const std::string& value,
                          const std::string& file);

// The reason of the HDF5 call that just failed, from the default error stack: the system's
// message when a file operation failed ("No space left on device", "Read-only file system"),
// else the innermost description; "" when the stack is empty. Clears the stack.
std::string Hdf5Reason();

}  // namespace ness::io
