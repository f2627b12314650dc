// What the 3D view draws and picks (docs/studio.md#structure): the face, the character around it
// (the neck and, shown on request, the body; the eyes, teeth and tongue), the skull and jaw
// beside it and the region spheres on the GPU. The face is drawn straight from the Vulkan
// solver's buffer when there is one (docs/design.md#vulkan), from an upload otherwise; what
// picking needs on the host (the face, its BVH, the jaw's) is brought up to date only when a
// pick asks for it after a change, so a gesture's frames move no face to the host.
#pragma once

#include <memory>
#include <vector>

#include "bvh.h"
#include "editor/editor.h"
#include "editor/face_export.h"
#include "model/subdivision.h"
#include "renderer.h"
#include "viewport.h"
#include "vulkan_solver.h"

namespace facesculpt {

struct GpuMesh {
  Buffer vertices, indices;  // {vec4 position, vec4 normal} rows; uint32 triangles
  uint32_t count = 0;        // indices
};

class SceneMeshes : public PickTargets {
 public:
  // `vulkan`: the solver whose face buffer is drawn, or null (the face is uploaded).
  static Result<std::unique_ptr<SceneMeshes>> create(VulkanContext* context, const Model& model, VulkanSolver* vulkan);
  // After an edit: the bones' vertex buffers when they moved, and on the cpu backend the
  // face's (the Vulkan solver's face buffer holds its face already). Picking's copies are
  // only marked out of date.
  Status refresh(const Editor& editor);
  // The expression preview (docs/studio.md: the panel): with any weight non-zero, the face now
  // plus sum_e weights[e] * (expression e carried onto it) is drawn instead of the face, from an
  // upload (#V x 32 bytes when the weights or the face change); the editor, its face and the
  // session stay as they are. weights  #E in 0..1 (empty or all zero: no preview). Off while a
  // gesture is under way.
  Status preview(const Editor& editor, const std::vector<double>& weights);
  bool previewing() const { return previewing_; }

  // How much of the character's body is drawn around the face (its eyes, teeth and tongue are
  // drawn whatever it is).
  enum class Body { kHidden, kNeck, kWhole };
  // The face, the character around it, the bones, and the region of influence around `focus`
  // (a face vertex, or -1).
  std::vector<MeshDraw> draws(int focus, const DragTool& tool, Body body = Body::kWhole) const;
  // The skull and jaw inside a see-through skin (true) or beside the face, where the jaw can be
  // dragged (false; jaw_bvh() is null while they are on the face).
  void set_bones_on_face(bool on) { bones_on_face_ = on; }
  // The view's picture of the scene now, for the Viewport; it picks on this object.
  Scene scene(const View& view, const Editor& editor);

  // PickTargets. On the Vulkan backend the face is read back (#V x 32 bytes) the first time
  // it is asked for after a change; null if that fails (error() says why).
  const std::vector<Vec3>* face() override;
  const TriangleBvh* face_bvh() override;
  const TriangleBvh* jaw_bvh() override;
  const std::string& error() const { return error_; }
  int face_reads() const { return face_reads_; }  // times the face came back from the device

 private:
  SceneMeshes() = default;
  // `rgb` (may be null): per vertex a packed 8-bit colour for the normal's w (mesh.vert).
  Status write_vertices(GpuMesh* mesh, const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F,
                        const std::vector<float>* rgb = nullptr);
  Status refresh_bones(const Editor& editor);
  // The character around the face (docs/design.md#character) for the face now: after each op,
  // not during a gesture (the body is set once the face is; face edits leave it nearly still).
  Status refresh_character(const Editor& editor);
  GpuMesh* helper_mesh(const std::string& name);  // teeth or tongue, or null

  VulkanContext* ctx_ = nullptr;
  VulkanSolver* vulkan_ = nullptr;
  const Model* model_ = nullptr;
  std::vector<Triangle> face_tris_;
  std::vector<std::vector<int>> skull_polygons_, jaw_polygons_;
  GpuMesh face_, skull_, jaw_, sphere_;
  // The character: the body's polygons outside the face over its vertices (whole, and the neck
  // and shoulders alone), the eyeball proxy, teeth and tongue. Empty when the model has none.
  GpuMesh body_, neck_, eyes_, teeth_upper_, teeth_lower_, tongue_;
  std::vector<std::vector<int>> body_polygons_;
  CharacterTopology topology_;  // the character's mesh at the face's level
  Subdivision eye_refined_;     // the proxy three Catmull-Clark levels finer, for its iris
  std::vector<float> eye_rgb_;  // #refined: the iris texture at each refined vertex, packed
  std::unique_ptr<BodyField> field_;
  std::vector<Vec3> face_now_;                       // the face as last known on the host
  bool face_stale_ = true;                           // the device's face changed since face_now_ was read
  std::vector<Vec3> jaw_drawn_;                      // the jaw as drawn (beside the face)
  std::unique_ptr<TriangleBvh> face_bvh_, jaw_bvh_;  // null: to be built when asked for
  BoneState shown_bones_;                            // what the bone buffers hold
  bool bones_shown_ = false;
  bool bones_on_face_ = false;
  std::string error_;
  int face_reads_ = 0;
  GpuMesh preview_;  // the previewed face's vertices (face_'s indices)
  bool previewing_ = false;
  std::vector<double> preview_weights_;    // what preview_ shows
  std::vector<std::vector<Vec3>> shapes_;  // #E the expressions on the face now (empty: stale)
};

}  // namespace facesculpt
