// SPDX-License-Identifier: MIT
// Sharded extraction (docs/extraction.md, section Sharding): image K of a collection split in
// N shards is every image whose name hashes to K (FNV-1a 64 of the name, modulo N), so that N
// processes given the same inputs take disjoint sets that together cover every image, whatever
// order they list them in; and the output names of the shards ("features.1-of-3.h5").
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ness/image_input.hpp"

namespace ness {

// Shard `index` of `count`: 0 <= index < count, count in [1, kMaxShards]. The default (0 of 1)
// is the whole collection.
constexpr int kMaxShards = 1000000;

struct ShardSpec {
  int index = 0;
  int count = 1;

  // Whether this is a real split (count > 1).
  bool sharded() const { return count > 1; }
  bool Check(std::string* error) const;
};

// "K/N" as written on the command line (`--shard 1/3`); ToString(ParseShard(s)) == s for
// canonical decimal text.
std::string ToString(const ShardSpec& shard);
// Parses "K/N" (decimal, no sign, no spaces). Throws InvalidArgument naming `option` and the
// rule broken ("--shard = 3/3: K must be in [0, N - 1] ...").
ShardSpec ParseShard(const std::string& text, const std::string& option = "--shard");

// FNV-1a, 64 bits (offset basis 14695981039346656037, prime 1099511628211), of the bytes of
// `name`: the image's name in the output (ImageFeatures::name, the HDF5 group name). A stable
// function of the name alone: never change it, shards written before would no longer merge.
uint64_t ShardHash(const std::string& name);
// ShardHash(name) % count; count >= 1.
int ShardOf(const std::string& name, int count);

// The entries of `images` in `shard`, in their order. Entries with an error are kept by the
// shard their name (or, without a name, their path) falls in, so each is reported exactly once.
std::vector<ImageEntry> SelectShard(const std::vector<ImageEntry>& images, const ShardSpec& shard);

// The output of one shard: "<stem>.<K>-of-<N><extension>" ("features.h5", 1/3 ->
// "features.1-of-3.h5"; "out/feats" -> "out/feats.1-of-3"); unchanged when !shard.sharded()
// or `output` names no file ("out/").
std::string ShardedOutputPath(const std::string& output, const ShardSpec& shard);
// The inverse on a file name: the shard a "<stem>.<K>-of-<N>.<ext>" path names, nullopt when
// it names none (or an invalid one).
std::optional<ShardSpec> ShardFromPath(const std::string& path);

}  // namespace ness
