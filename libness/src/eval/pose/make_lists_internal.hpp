// SPDX-License-Identifier: MIT
// Internal: the per-dataset list builders behind ness::MakePairList (make_lists.hpp), one file
// each: make_lists_imcpt.cpp, make_lists_megadepth.cpp, make_lists_scannet.cpp.
#pragma once

#include <string>

#include "ness/eval/make_lists.hpp"

namespace ness::pose_internal {

// `scene`'s rows appended to *list; options already checked.
void AddImcPtScene(const MakeListsOptions& options, const std::string& scene, PairList* list);
void AddMegaDepthScene(const MakeListsOptions& options, const std::string& scene, PairList* list);
void AddScanNetScene(const MakeListsOptions& options, const std::string& scene, PairList* list);

// "a/b/c.jpg" -> "c".
std::string Stem(const std::string& path);

}  // namespace ness::pose_internal
