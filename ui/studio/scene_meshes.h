// What the 3D view draws and picks (docs/studio.md#structure): the face, the skull and jaw
// beside it and the region spheres on the GPU, and the current face and jaw with their BVHs on
// the host. The face is drawn straight from the Vulkan solver's buffer when there is one
// (docs/design.md#vulkan), from an upload otherwise.
#pragma once

#include <memory>
#include <vector>

#include "bvh.h"
#include "editor/editor.h"
#include "renderer.h"
#include "viewport.h"
#include "vulkan_solver.h"

namespace facesculpt {

struct GpuMesh {
  Buffer vertices, indices;  // {vec4 position, vec4 normal} rows; uint32 triangles
  uint32_t count = 0;        // indices
};

class SceneMeshes {
 public:
  // `vulkan`: the solver whose face buffer is drawn, or null (the face is uploaded).
  static Result<std::unique_ptr<SceneMeshes>> create(VulkanContext* context, const Model& model, VulkanSolver* vulkan);
  // After an edit: the picking BVHs, the bones when they moved, and the face: re-blended on the
  // device after an op that changed it without a solve (a solve leaves the blend in the face
  // buffer already), uploaded on the cpu backend.
  Status refresh(const Editor& editor, bool solved);
  // The face and bones, and the region of influence around `focus` (a face vertex, or -1).
  std::vector<MeshDraw> draws(int focus, const DragTool& tool) const;
  // The view's picture of the scene now, for the Viewport.
  Scene scene(const View& view, const Editor& editor) const;
  const std::vector<Vec3>& face() const { return face_now_; }
  const TriangleBvh& face_bvh() const { return *face_bvh_; }

 private:
  SceneMeshes() = default;
  Status write_vertices(GpuMesh* mesh, const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F);
  Status refresh_bones(const Editor& editor);

  VulkanContext* ctx_ = nullptr;
  VulkanSolver* vulkan_ = nullptr;
  std::vector<Triangle> face_tris_;
  std::vector<std::vector<int>> skull_polygons_, jaw_polygons_;
  GpuMesh face_, skull_, jaw_, sphere_;
  std::vector<Vec3> face_now_;
  std::unique_ptr<TriangleBvh> face_bvh_, jaw_bvh_;  // the jaw as drawn (beside the face)
  BoneState shown_bones_;                            // what the bone buffers hold
};

}  // namespace facesculpt
