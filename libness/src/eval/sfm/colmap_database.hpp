// SPDX-License-Identifier: MIT
// Internal: edits of a COLMAP database (SQLite; the schema of COLMAP 3.6-3.8).
#pragma once

#include <map>
#include <string>

#include "libness/src/eval/sfm/colmap_text.hpp"

namespace ness::sfm {

// Gives every image of the database the intrinsics of `cameras_by_name[image name]` (model,
// size, parameters, prior_focal_length = 1), editing the camera row the image refers to (COLMAP's
// importer makes one camera per image). Returns the number of images updated. Throws IoError
// naming the database when it cannot be opened or edited, when an image has no entry, or when its
// size differs from the reference camera's.
int SetImageCameras(const std::string& database_path,
                    const std::map<std::string, TextCamera>& cameras_by_name);

}  // namespace ness::sfm
