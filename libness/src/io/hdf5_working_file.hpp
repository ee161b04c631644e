// SPDX-License-Identifier: MIT
// The working file of an HDF5 output, shared by the feature writer and the matches writer:
// the output is locked ("<output>.lock"), temporary files of ended runs are removed, and the
// datasets go into "<output>.tmp.*" (a copy of the existing output when resuming).
// Checkpoint() copies the working file over <output> (temporary copy, fsync, rename), Commit()
// renames it there, so <output> is always absent, its previous version or complete. Also the
// settings an output records as root attributes (listed in `ness_settings`) and their check
// when resuming. Internal to libness.
#pragma once

#include <hdf5.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "libness/src/io/hdf5_handle.hpp"
#include "libness/src/io/output_lock.hpp"
#include "libness/src/io/output_settings.hpp"

namespace ness::io {

class Hdf5WorkingFile {
 public:
  // Locks `output` (IoError when another writer holds it), removes its stale temporary files
  // and opens the working file: with `resume` and an existing `output`, a copy of it, after
  // `check_read(output)` ran in a child process (CheckReadInChild: a libhdf5 crash on a damaged
  // file becomes an IoError naming it); otherwise a new empty file. Throws IoError naming
  // `output` ("<output>: --resume: not an HDF5 file ..." for a file HDF5 does not recognise).
  Hdf5WorkingFile(const std::string& output,
                  bool resume,
                  const std::function<void(const std::string& path)>& check_read);
  // Abandon().
  ~Hdf5WorkingFile();
  Hdf5WorkingFile(const Hdf5WorkingFile&) = delete;
  Hdf5WorkingFile& operator=(const Hdf5WorkingFile&) = delete;

  // The open working file; valid until Commit() or Abandon().
  hid_t get() const { return file_.get(); }
  bool valid() const { return file_.valid(); }
  // Whether the working file started as a copy of an existing output.
  bool resumed() const { return resumed_; }
  const std::string& output() const { return output_; }
  // Temporary files of ended runs removed when the working file was opened.
  const std::vector<std::string>& stale_files_removed() const { return stale_; }

  // Makes <output> a durable copy of the working file (closed, copied, reopened). Throws
  // IoError; <output> then keeps its previous version.
  void Checkpoint();
  // Closes the working file and renames it over <output>. No-op when already closed.
  void Commit();
  // Closes and removes the working file; <output> keeps its last checkpoint.
  void Abandon();

  // Writes `settings` as string root attributes and their keys as `ness_settings`.
  void WriteSettings(const Settings& settings);
  // Resuming: the settings the output records (the keys it lists and those of `settings`)
  // must equal `settings`; otherwise Abandon() and InvalidArgument naming the first
  // difference (CompareSettings).
  void CheckSettings(const Settings& settings);
  // What CheckSettings reads, for a check_read function run in the child process.
  static void ReadSettings(hid_t file, const Settings& settings);

 private:
  void Open();
  void Close();

  std::string output_;
  std::unique_ptr<OutputLock> lock_;
  std::vector<std::string> stale_;
  std::string tmp_;
  Hdf5Handle file_;
  bool resumed_ = false;
};

}  // namespace ness::io
