// MakeHuman morph targets: text lines "vertexIndex dx dy dz" (decimetres, sparse offsets from
// the hm08 base mesh), plain or gzip-compressed.
#pragma once

#include <filesystem>
#include <vector>

#include "mesh.h"
#include "result.h"

namespace facesculpt {

struct TargetOffset {
  int vertex;
  Vec3 delta;
};
using Target = std::vector<TargetOffset>;

// Reads a .target or .target.gz; indices must be < vertex_count. Errors name file and line.
Result<Target> read_target(const std::filesystem::path& path, int vertex_count);

}  // namespace facesculpt
