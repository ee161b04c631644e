// SPDX-License-Identifier: MIT
// The four FeatureWriter implementations, created by FeatureWriter::Create. Internal.
#pragma once

#include <memory>

#include "ness/feature_io.hpp"

#include "libness/src/io/colmap_db_writer.hpp"  // CreateColmapDbWriter

namespace ness::io {

std::unique_ptr<FeatureWriter> CreateHdf5Writer(const FeatureWriterOptions& options);
std::unique_ptr<FeatureWriter> CreateColmapWriter(const FeatureWriterOptions& options);
std::unique_ptr<FeatureWriter> CreateNpzWriter(const FeatureWriterOptions& options);

}  // namespace ness::io
