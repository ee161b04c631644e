// SPDX-License-Identifier: MIT
// HDF5 helpers of the feature writer (see hdf5_util.hpp).
#include "libness/src/io/hdf5_util.hpp"

#include <algorithm>
#include <vector>

#include "ness/error.hpp"

#include "libness/src/io/hdf5_handle.hpp"

namespace ness::io {

namespace {

struct GroupsHolding {
  std::string leaf;
  std::set<std::string> groups;
};

// Collects "a/b.jpg" for every group holding a dataset named `leaf`.
herr_t CollectGroup(hid_t, const char* name, const H5O_info_t* info, void* data) {
  if (info->type != H5O_TYPE_DATASET) return 0;
  auto* out = static_cast<GroupsHolding*>(data);
  const std::string path = name;
  const std::string& leaf = out->leaf;
  if (path == leaf) return 0;  // a dataset at the root is in no group
  if (path.size() > leaf.size() + 1 &&
      path.compare(path.size() - leaf.size(), leaf.size(), leaf) == 0 &&
      path[path.size() - leaf.size() - 1] == '/') {
    out->groups.insert(path.substr(0, path.size() - leaf.size() - 1));
  }
  return 0;
}

herr_t Collect(unsigned, const H5E_error2_t* error, void* data) {
  if (error->desc != nullptr && *error->desc != '\0') {
    static_cast<std::vector<std::string>*>(data)->push_back(error->desc);
  }
  return 0;
}

}  // namespace

// IEEE binary16, little endian, as h5py defines NumPy's float16 (HDF5 1.10 has no predefined
// one). Created once; HDF5 closes it at exit.
hid_t Hdf5HalfType() {
  static const hid_t type = [] {
    const hid_t t = H5Tcopy(H5T_IEEE_F32LE);
    H5Tset_fields(t, 15, 10, 5, 0, 10);
    H5Tset_size(t, 2);
    H5Tset_ebias(t, 15);
    return t;
  }();
  return type;
}

hid_t Hdf5FileType(const std::string& descr) {
  if (descr == "<f2") return Hdf5HalfType();
  if (descr == "<f4") return H5T_IEEE_F32LE;
  if (descr == "<i8") return H5T_STD_I64LE;
  if (descr == "|u1") return H5T_STD_U8LE;
  throw InvalidArgument("hdf5 writer: unsupported dtype " + descr);
}

hid_t Hdf5NativeType(const std::string& descr) {
  if (descr == "<f2") return Hdf5HalfType();  // the bytes are float16 already
  if (descr == "<f4") return H5T_NATIVE_FLOAT;
  if (descr == "<i8") return H5T_NATIVE_INT64;
  return H5T_NATIVE_UINT8;
}

std::set<std::string> Hdf5GroupsHolding(hid_t file,
                                        const std::string& path,
                                        const std::string& leaf,
                                        const std::string& what) {
  GroupsHolding found{leaf, {}};
  if (H5Ovisit(file, H5_INDEX_NAME, H5_ITER_NATIVE, CollectGroup, &found) < 0) {
    throw IoError(path + ": cannot list the " + what +
                  " of the HDF5 file (a damaged file?): " + Hdf5Reason());
  }
  return found.groups;
}

std::set<std::string> Hdf5ImageGroups(hid_t file, const std::string& path) {
  return Hdf5GroupsHolding(file, path, "keypoints", "images");
}

std::optional<std::string> ReadStringAttribute(hid_t object, const std::string& name) {
  if (H5Aexists(object, name.c_str()) <= 0) return std::nullopt;
  const Hdf5Handle attr(H5Aopen(object, name.c_str(), H5P_DEFAULT));
  if (!attr.valid()) return std::nullopt;
  const Hdf5Handle type(H5Aget_type(attr.get()));
  if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get())) return std::nullopt;
  std::string text(H5Tget_size(type.get()), '\0');
  const Hdf5Handle mem(H5Tcopy(H5T_C_S1));
  H5Tset_size(mem.get(), text.size());
  H5Tset_strpad(mem.get(), H5T_STR_NULLPAD);
  if (H5Aread(attr.get(), mem.get(), text.data()) < 0) return std::nullopt;
  text.resize(std::min(text.size(), text.find('\0')));
  return text;
}

void WriteStringAttribute(hid_t object,
                          const std::string& name,
                          const std::string& value,
                          const std::string& file) {
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  const Hdf5Handle type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type.get(), std::max<size_t>(1, value.size()));
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  const Hdf5Handle space(H5Screate(H5S_SCALAR));
  const Hdf5Handle attr(
      H5Acreate2(object, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT));
  if (!attr.valid() || H5Awrite(attr.get(), type.get(), value.c_str()) < 0) {
    throw IoError(file + ": cannot write the attribute " + name + ": " + Hdf5Reason());
  }
}

std::string Hdf5Reason() {
  std::vector<std::string> descriptions;  // outermost (the API call) first
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, Collect, &descriptions);
  H5Eclear2(H5E_DEFAULT);
  // File-driver errors carry the system's message: "..., errno = 28, error message = 'No
  // space left on device', ...".
  const std::string marker = "error message = '";
  for (const auto& d : descriptions) {
    const size_t at = d.find(marker);
    if (at == std::string::npos) continue;
    const size_t end = d.find('\'', at + marker.size());
    if (end != std::string::npos) return d.substr(at + marker.size(), end - at - marker.size());
  }
  return descriptions.empty() ? "HDF5 gave no reason" : descriptions.back();
}

}  // namespace ness::io
