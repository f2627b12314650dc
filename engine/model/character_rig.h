// What a model carries to make a whole character of its face (docs/design.md#character):
// MakeHuman's hm08 body, its default skeleton and skin weights, the macro targets that shape the
// body for the semantic sliders, and the eyeball proxy with its iris texture. All in the model's
// head frame and millimetres. A model without it (format 2 and older) exports the head alone.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <string>
#include <vector>

#include "mesh.h"
#include "model/helper_mesh.h"

namespace facesculpt {

// One of MakeHuman's macro targets over the body, and where it sits in MakeHuman's mix
// (docs/design.md#character-body): ethnic x gender x age for an ethnic target; gender x age x
// body weight for a universal one (average muscle).
struct MacroTarget {
  std::string name;               // e.g. "african-female-young"
  int ethnicity = -1;             // 0 african, 1 asian, 2 caucasian; -1: universal
  int gender = 0;                 // 0 female, 1 male
  int age = 0;                    // 0 baby, 1 child, 2 young, 3 old
  int body_weight = 1;            // universal only: 0 min, 1 average, 2 max
  std::vector<int> vertex;        // body vertices it moves, ascending
  std::vector<Vec3> delta;        // #vertex offsets (mm)
  std::vector<Vec3> joint_delta;  // #J offsets of the skeleton's joints (mm)
};

// A bone of the skeleton: its head and tail are joints; parents come before their children.
struct SkeletonBone {
  std::string name;
  int parent = -1;           // index into CharacterRig::bones, -1 for the root
  int head = -1, tail = -1;  // indices into CharacterRig::joints
};

// A bone's skin weights over the body (MakeHuman's default_weights.mhw, body vertices only).
struct BoneWeights {
  std::vector<int> vertex;     // ascending
  std::vector<double> weight;  // #vertex, in (0, 1]
};

// The eyeball proxy (MakeHuman's low-poly eyes): each vertex is a vertex of one of the model's
// eye helpers, so that it sits where the sculpted face puts the eyes.
struct EyeProxy {
  std::vector<std::vector<int>> F;  // polygons over the proxy's vertices
  std::vector<Vec2> uv;             // #P texture coordinates (bottom-up, as OBJ)
  std::vector<std::string> helper;  // #P: which helper (eye_l or eye_r) the vertex is of
  std::vector<int> local;           // #P: its index among that helper's vertices
  std::string texture_png;          // the iris texture, PNG bytes
};

// The labels of a face: what MakeHuman's macro sliders take.
struct CharacterLabels {
  double age = 25;                                       // years
  double gender = 0.5;                                   // male fraction, 0..1
  std::array<double, 3> ethnic{1. / 3, 1. / 3, 1. / 3};  // african, asian, caucasian (sum 1)
  double bmi = 22;                                       // kg/m^2
};

struct CharacterRig {
  std::vector<Vec3> body;                    // #B rest positions of hm08's body (mm, head frame)
  std::vector<std::vector<int>> body_faces;  // polygons over the body
  std::vector<Vec2> body_uv;                 // #B texture coordinates (MakeHuman's layout)
  std::vector<int> face_body;                // #V0: the corpus face vertex's body vertex
  std::vector<std::string> joint_names;      // #J
  std::vector<Vec3> joints;                  // #J rest positions (mm)
  std::vector<SkeletonBone> bones;           // MakeHuman's default skeleton, parents first
  std::vector<BoneWeights> weights;          // #bones
  std::vector<MacroTarget> macro;
  // MakeHuman's body-weight parameter from BMI, as the corpus drew it:
  // w = clamp(0.5 + weight_per_bmi (bmi - reference_bmi), 0, 1).
  double reference_bmi = 22, weight_per_bmi = 0;
  CharacterLabels mean;  // the labels of the model's mean face
  EyeProxy eyes;

  bool empty() const { return body.empty(); }
};

// MakeHuman's age parameter in [0, 1] for an age in years (1 yr -> 0, 11 -> 0.1875, 25 -> 0.5,
// 90 -> 1), and the tent weights of its baby/child/young/old targets.
double makehuman_age_parameter(double years);
std::array<double, 4> makehuman_age_weights(double a);

// MakeHuman's body-weight parameter's min/average/max target weights for w in [0, 1]:
// max = max(0, 2w - 1), min = max(0, 1 - 2w), average = 1 - max - min.
std::array<double, 3> makehuman_body_weight_weights(double w);

// The labels' ethnic weights as MakeHuman keeps them: non-negative, summing to 1 (a third each
// when none is positive).
std::array<double, 3> ethnic_mix(const CharacterLabels& labels);

// Each macro target's weight for `labels` (#macro), as MakeHuman mixes them.
std::vector<double> macro_weights(const CharacterRig& rig, const CharacterLabels& labels);

// The body and joints of hm08 shaped by `weights` (#macro), before any alignment:
// V = body + sum_t w_t delta_t, J = joints + sum_t w_t joint_delta_t.
void shaped_body(const CharacterRig& rig, const std::vector<double>& weights, std::vector<Vec3>* V,
                 std::vector<Vec3>* J);

// Index of the bone or joint named `name`, or -1.
int bone_index(const CharacterRig& rig, const std::string& name);

}  // namespace facesculpt
