// An edit op as a typed value (docs/design.md#edit-ops): what a user does to the face, the same
// for the CLI's scripts, the studio's gestures, sessions and any binding. Read from and written
// to the JSON of docs/script.md; checked against a model before anything runs.
//
//   auto op = edit_op_from_json(j, "op 3");          // structure: fields, types, finite numbers
//   if (op) st = validate_edit_op(*op, model, "op 3"); // against the model: vertices, landmarks, ...
//   editor.apply(*op);
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <variant>

#include "editor/edit_mode.h"
#include "editor/view.h"
#include "model/model.h"
#include "result.h"

namespace facesculpt {

// A point on the face: exactly one of a vertex index, a landmark name, or a position whose
// nearest vertex on the current face is meant (resolved when the op is applied).
struct PointRef {
  std::optional<int> vertex;
  std::optional<std::string> landmark;
  std::optional<Vec3> near;
};

namespace ops {

struct Mode {  // bake, then switch mode
  EditMode mode = EditMode::kDirect;
};
struct Drag {  // the point to `to`, or by `by` from where it is when the op begins
  PointRef point;
  std::optional<Vec3> to, by;
  double inner = 15, outer = 40;  // mm
};
struct Drag2d {  // the point's projection in `view` to pixel `to_px`
  PointRef point;
  View view;
  Eigen::Vector2d to_px = Eigen::Vector2d::Zero();
  double inner = 15, outer = 40;
};
struct SemanticRegion {
  PointRef center;
  double inner = 15, outer = 40;
};
struct Semantic {  // a slider relative to the baked face (years, kg/m^2, fractions)
  std::string feature;
  double value = 0;
  std::optional<SemanticRegion> region;  // none: global, the bones follow
};
struct Bone {    // a bone PCA coefficient in standard deviations
  int bone = 0;  // 0 skull, 1 jaw
  int pc = 0;
  double value = 0;
};
struct BoneMove {  // the jaw's pose relative to the baked one: rotation about the condyles, then translation
  Vec3 translate = Vec3::Zero(), rotate_deg = Vec3::Zero();
};
struct Bake {};
struct Symmetry {
  bool on = false;
};
struct Undo {};
struct Redo {};
struct Random {  // a random plausible face: the semantic sliders drawn from the corpus' ranges
  uint64_t seed = 1;
  double scale = 1;
};
struct BonesFollow {  // direct edits infer the bones from the skin (docs/design.md#bone-inference)
  bool on = false;
};

}  // namespace ops

using EditOp = std::variant<ops::Mode, ops::Drag, ops::Drag2d, ops::Semantic, ops::Bone, ops::BoneMove, ops::Bake,
                            ops::Symmetry, ops::Undo, ops::Redo, ops::Random, ops::BonesFollow>;

// The op's name in scripts: "mode", "drag", "drag2d", "semantic", "bone", "bone_move", "bake",
// "symmetry", "undo", "redo", "random", "bones_follow".
const char* edit_op_name(const EditOp& op);

// Parses one op of a script or session. Errors are one line starting with `where` (say "op 3")
// and the op's name: `op 3 (drag): "to" has NaN, Inf or a non-number`.
Result<EditOp> edit_op_from_json(const nlohmann::json& j, const std::string& where);
// The JSON that edit_op_from_json reads back to the same op (doubles round-trip exactly).
nlohmann::json edit_op_to_json(const EditOp& op);

// Checks an op against `model`: vertices in range, landmarks and features known, bone modes in
// range, radii 0 <= inner < outer, views usable. Same message form as edit_op_from_json.
Status validate_edit_op(const EditOp& op, const Model& model, const std::string& where);

// Both: what every front end does with an op it did not make itself.
Result<EditOp> read_edit_op(const nlohmann::json& j, const Model& model, const std::string& where);

}  // namespace facesculpt
