// SPDX-License-Identifier: MIT
// The three FeatureWriter implementations, created by FeatureWriter::Create. Internal.
#pragma once

#include <memory>

#include "ness/feature_io.hpp"

namespace ness::io {

std::unique_ptr<FeatureWriter> CreateHdf5Writer(const FeatureWriterOptions& options);
std::unique_ptr<FeatureWriter> CreateColmapWriter(const FeatureWriterOptions& options);
std::unique_ptr<FeatureWriter> CreateNpzWriter(const FeatureWriterOptions& options);

}  // namespace ness::io
