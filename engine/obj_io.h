// Wavefront OBJ reading and writing (positions and polygon faces; texture/normal indices are
// read past and not kept).
#pragma once

#include <filesystem>
#include <string>

#include "mesh.h"
#include "result.h"

namespace facesculpt {

struct ObjReadOptions {
  // When set, only faces that follow `g <group>` are kept (all vertices are always read, so
  // indices stay those of the file).
  std::string only_group;
};

// Reads `path`; a malformed line is an error naming the file and the line number.
Result<Mesh> read_obj(const std::filesystem::path& path, const ObjReadOptions& options = {});

// The OBJ text of `m`: positions with 4 decimals (0.1 micrometre in mm) so that equal meshes
// give equal bytes, then faces (1-based). `header` lines are written as comments.
std::string obj_text(const Mesh& m, const std::string& header = "");

}  // namespace facesculpt
