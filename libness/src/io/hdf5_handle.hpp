// SPDX-License-Identifier: MIT
// RAII for the HDF5 C API: Hdf5Handle owns one identifier (file, group, dataset, dataspace,
// datatype, attribute or property list) and closes it with the H5?close of its kind;
// Hdf5ErrorsSilenced turns HDF5's stderr error printing off for a scope. Internal to libness.
#pragma once

#include <hdf5.h>

#include <utility>

namespace ness::io {

class Hdf5Handle {
 public:
  Hdf5Handle() = default;
  // Takes `id` as returned by an H5*open / H5*create / H5*copy / H5*get_* call; a negative id
  // (a failed call) is held as invalid. Never wrap a predefined type such as H5T_NATIVE_FLOAT.
  explicit Hdf5Handle(hid_t id) : id_(id) {}
  Hdf5Handle(const Hdf5Handle&) = delete;
  Hdf5Handle& operator=(const Hdf5Handle&) = delete;
  Hdf5Handle(Hdf5Handle&& other) noexcept : id_(std::exchange(other.id_, -1)) {}
  Hdf5Handle& operator=(Hdf5Handle&& other) noexcept {
    if (this != &other) {
      Close();
      id_ = std::exchange(other.id_, -1);
    }
    return *this;
  }
  ~Hdf5Handle() { Close(); }

  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }
  // Gives the identifier up without closing it (the caller owns it then).
  hid_t release() { return std::exchange(id_, -1); }

  // Closes the identifier now (a no-op when invalid) and returns the close call's status, for
  // callers that report a failed close (a file's close flushes it).
  herr_t Close() {
    if (id_ < 0) return 0;
    const hid_t id = std::exchange(id_, -1);
    struct Closer {
      H5I_type_t type;
      herr_t (*close)(hid_t);
    };
    static const Closer kClosers[] = {{H5I_FILE, H5Fclose},
                                      {H5I_GROUP, H5Gclose},
                                      {H5I_DATASET, H5Dclose},
                                      {H5I_DATASPACE, H5Sclose},
                                      {H5I_DATATYPE, H5Tclose},
                                      {H5I_ATTR, H5Aclose},
                                      {H5I_GENPROP_LST, H5Pclose}};
    const H5I_type_t type = H5Iget_type(id);
    for (const Closer& c : kClosers) {
      if (c.type == type) return c.close(id);
    }
    return H5Idec_ref(id) < 0 ? -1 : 0;
  }

 private:
  hid_t id_ = -1;
};

// Switches HDF5's automatic error printing off for the guard's lifetime (errors are reported
// through return codes and IoError instead) and restores the previous handler after.
class Hdf5ErrorsSilenced {
 public:
  Hdf5ErrorsSilenced() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  Hdf5ErrorsSilenced(const Hdf5ErrorsSilenced&) = delete;
  Hdf5ErrorsSilenced& operator=(const Hdf5ErrorsSilenced&) = delete;
  ~Hdf5ErrorsSilenced() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

}  // namespace ness::io
