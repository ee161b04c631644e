// SPDX-License-Identifier: MIT
// The colmap-db FeatureWriter (ness/feature_io.hpp): features written straight into a COLMAP
// database (colmap_db.hpp), created by FeatureWriter::Create. Internal to libness.
#pragma once

#include <memory>

#include "ness/feature_io.hpp"

namespace ness::io {

// Locks <options.output> and opens its working copy: with resume and an existing database, a
// copy of it whose schema (CheckColmapSchema) and `ness_settings` (they must be
// options.attributes) are checked; otherwise a new database (an existing one is replaced at the
// first checkpoint or at Commit). Throws IoError naming the database, InvalidArgument for other
// settings.
std::unique_ptr<FeatureWriter> CreateColmapDbWriter(const FeatureWriterOptions& options);

}  // namespace ness::io
