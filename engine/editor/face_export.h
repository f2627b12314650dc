// Writing the sculpted face and its bones: glTF 2.0 (.gltf with the buffer embedded, or .glb)
// or OBJ (the face in FILE.obj, the other parts beside it as FILE_<part>.obj). Every file is
// written to a temporary name and renamed.
//
// The glTF is a game asset (docs/design.md#export): the face with its texture coordinates and a
// skin material, the skull and jaw, the eyes, teeth and tongue as separate named meshes and
// nodes, a skin with the joints head (root), jaw (at the condyles), eye_l and eye_r, and on the
// face one morph target per semantic slider. Millimetres, stated in the asset's extras.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "editor/character.h"
#include "editor/editor.h"
#include "editor/session.h"
#include "model/model.h"
#include "result.h"
#include "solver/solver.h"

namespace facesculpt {

// The joints of the exported skin, in this order (their indices in JOINTS_0).
enum class Joint { kHead = 0, kJaw = 1, kEyeL = 2, kEyeR = 3 };
inline constexpr int kJointCount = 4;
inline constexpr const char* kJointNames[kJointCount] = {"head", "jaw", "eye_l", "eye_r"};

// A helper (eye, teeth, tongue) where the sculpted face puts it, and the joint that moves it.
struct PlacedHelper {
  std::string name;
  std::vector<Vec3> V;              // #H positions, head frame
  std::vector<std::vector<int>> F;  // polygons over V
  std::vector<Vec2> uv;             // #H, or empty
  Joint joint = Joint::kHead;
};

// A morph target of the face: per unit of a semantic feature, the change of every vertex.
struct FaceMorph {
  std::string name;         // the feature: age, bmi, gender, ...
  std::string unit;         // its unit ("year", "kg/m^2", "fraction")
  std::vector<Vec3> delta;  // #V displacements (mm) at weight 1
};

// The whole character of a game asset (docs/design.md#character): one skinned body mesh with
// the face set into it, MakeHuman's default skeleton, the eyeball proxy with its iris texture.
struct ExportedBody {
  CharacterTopology topology;           // the finest level
  std::vector<CharacterTopology> lods;  // coarser levels of the face part (MSFT_lod), finest first
  std::vector<Vec3> V;                  // #C positions (the face's #V first, as ExportedHead::face)
  std::vector<Vec2> uv;                 // #C
  CharacterSkin skin;                   // #C
  std::vector<FaceMorph> morphs;        // #C displacements each: sliders (whole body), expressions (face)
  std::vector<std::string> bone_names;  // the skeleton, parents first
  std::vector<int> bone_parent;
  std::vector<Vec3> bone_head;  // bind positions (head frame, mm)
  int head_bone = 0, jaw_bone = 0, eye_bone[2] = {0, 0};
  std::vector<Vec3> eyes;  // #P the eyeball proxy's positions
  std::vector<std::vector<int>> eye_F;
  std::vector<Vec2> eye_uv;                // #P
  std::vector<int> eye_joint;              // #P bone of each
  std::string eye_png;                     // iris texture (PNG bytes)
  Vec3 skin_colour = Vec3(0.6, 0.4, 0.3);  // linear RGB
};

struct ExportedHead {
  std::vector<Vec3> face;               // #V
  std::vector<std::vector<int>> faces;  // the model's polygons
  BoneState bones;                      // current skull and jaw vertices
  const BoneModel* skull = nullptr;     // their triangles
  const BoneModel* jaw = nullptr;
  std::vector<Vec2> uv;               // #V texture coordinates (model's), or empty
  std::vector<PlacedHelper> helpers;  // eyes, teeth, tongue (the model's; may be empty)
  // The skin (empty: none written). Joint positions are their bind pose, head frame.
  std::vector<double> jaw_weight;  // #V: the face vertex's weight on the jaw (the rest on the head)
  Vec3 joint_position[kJointCount] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  std::vector<FaceMorph> morphs;  // on the face (empty: none); see slider_morphs
  // The jaw's turn about its joint at jawOpen = 1 (identity: none): the jaw, lower teeth and
  // tongue carry it as their own jawOpen morph target (docs/design.md#expressions).
  Eigen::Matrix3d jaw_open = Eigen::Matrix3d::Identity();
  nlohmann::json character;  // the character code for asset.extras (null: none)
  // Levels of detail of the face in a glTF: 1 + how many coarser Catmull-Clark levels, at most
  // 1 + the model's subdivisions (docs/design.md#export).
  int lods = 1;
  // The whole character (empty V: the head alone, as a model without a character exports).
  ExportedBody body;
  bool with_bones = true;  // the skull and jaw as meshes (a character: only on request)
};

// What an export writes besides the face: levels of detail, the head alone or the character.
struct ExportOptions {
  int lods = 1;
  bool head_only = false;   // today's head, even when the model has a character
  bool with_bones = false;  // the character's skull and jaw meshes (hidden by default)
};

// What an editor shows now: its face and bones with the model's polygons and bone triangles,
// the texture coordinates, the helpers placed by the face and the jaw, and the skin's weights
// and joints. No morph targets: slider_morphs solves for those.
ExportedHead exported_head(const Editor& editor);

// One morph target per semantic feature of the model, linearized at the editor's face: the face
// with that slider one unit further than now, minus the face now. Solved on the CPU on a fresh
// editor over the editor's initial_model() that replays its log, so the editor itself is left
// as it is. Refused during a gesture.
Result<std::vector<FaceMorph>> slider_morphs(const Editor& editor);

// The model's expressions (docs/design.md#expressions) carried onto `face` by deformation
// transfer from the model's mean face: one morph target each, named by ARKit, unit "weight"
// (ARKit weights run 0..1). Empty when the model has none.
Result<std::vector<FaceMorph>> expression_morphs(const Model& model, const std::vector<Vec3>& face);

// The rotation about `joint` that best carries the chin (the face vertices within 20 mm of
// `chin_vertex`) from `face` to `face + delta`, least squares: q - joint = R (p - joint).
// `miss_mm` (may be null) gets the RMS distance left, `motion_mm` the chin's RMS motion.
Eigen::Matrix3d jaw_rotation(const std::vector<Vec3>& face, const std::vector<Vec3>& delta, const Vec3& joint,
                             int chin_vertex, double* miss_mm = nullptr, double* motion_mm = nullptr);

// What a game asset of the editor carries (facesculpt sculpt, the studio, the C ABI and Python
// write it): exported_head, the sliders' and the expressions' morph targets and the character
// code of `session`,
// which read_session opens again to go on editing. Refused during a gesture.
Result<ExportedHead> game_asset(const Editor& editor, const Session& session);

// The character of `head` (which game_asset made for `editor`, morph targets included): the body,
// its skeleton and weights, the body's morph targets (each slider's whole-body change: the face's
// from `head.morphs`, the body's from the macro targets one unit further), the eyes. The model
// must have a character. `field` (may be null: made here) is the model's BodyField, for a caller
// that makes many.
Result<ExportedBody> exported_body(const Editor& editor, const ExportedHead& head, const BodyField* field = nullptr);

// By the extension of `path`: .gltf, .glb or .obj.
Status export_head(const std::filesystem::path& path, const ExportedHead& head);

// What an editor shows, to `path` by its extension: a glTF or GLB as game_asset with
// `options.lods` levels of detail, the whole character when the model has one (unless
// `options.head_only`); an OBJ as exported_head. The one export that the CLI, the studio, the C
// ABI and Python share.
Status export_editor(const std::filesystem::path& path, const Editor& editor, const Session& session,
                     const ExportOptions& options = {});

}  // namespace facesculpt
