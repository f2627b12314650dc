// Writing the sculpted face and its bones: glTF 2.0 (.gltf with the buffer embedded, or .glb)
// with the face, skull and jaw as separate named meshes and nodes with normals, millimetres
// stated in the asset's extras; or OBJ (the face in FILE.obj, the bones beside it as
// FILE_skull.obj and FILE_jaw.obj). Every file is written to a temporary name and renamed.
#pragma once

#include <filesystem>

#include "model/model.h"
#include "result.h"
#include "editor/editor.h"
#include "solver/solver.h"

namespace facesculpt {

struct ExportedHead {
  std::vector<Vec3> face;                 // #V
  std::vector<std::vector<int>> faces;    // the model's polygons
  BoneState bones;                        // current skull and jaw vertices
  const BoneModel* skull = nullptr;       // their triangles
  const BoneModel* jaw = nullptr;
};

// What an editor shows now: its face and bones, with the model's polygons and bone triangles.
ExportedHead exported_head(const Editor& editor);

// By the extension of `path`: .gltf, .glb or .obj.
Status export_head(const std::filesystem::path& path, const ExportedHead& head);

}  // namespace facesculpt
