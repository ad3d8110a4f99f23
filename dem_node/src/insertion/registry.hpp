// The insertion registry: the scene's region keywords (oneof keyword -> region file) in one table,
// and the translation of one `insertion { ... }` of the settings (dem.proto) into an InsertionSpec.
// This is the one file of insertion/ that reads the settings schema; the rest knows no protobuf.
#pragma once

#include <string>

#include "insertion.hpp"

namespace quicksand::dem::v1 {
class Insertion;
}

namespace qs::dem {

// Reads and checks one `insertion { ... }` of the scene. `where_prefix` locates it in the scene
// (e.g. "scene.textproto:12:3"), `scene_dir` is the folder a relative file path is taken from.
// Throws ConfigError (where, what, rule, fix) for a value that cannot work: non-positive or
// non-finite sizes, an empty region, count 0 for a random region, negative rate/interval/start,
// weights not positive or not one per diameter, particles larger than the region, more solid
// volume than the region holds, continuous insertion on a lattice or file, a bad particle file
// (errors name path:line:col).
InsertionSpec insertion_from_config(const quicksand::dem::v1::Insertion& cfg,
                                    const std::string& where_prefix, const std::string& scene_dir,
                                    int material_index);

}  // namespace qs::dem
