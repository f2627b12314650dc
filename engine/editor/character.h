// The whole character of a sculpted face (docs/design.md#character): MakeHuman's hm08 body in
// the shape the semantic sliders give, the face set into it exactly, the rest of the head and
// the neck carried by a harmonic displacement field from the face, MakeHuman's default
// skeleton with its weights, and the eyeball proxy.
#pragma once

#include <Eigen/Sparse>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "editor/editor.h"
#include "model/model.h"
#include "result.h"

namespace facesculpt {

struct ExportedHead;

// How the character's one mesh is made of a face level and the body: its vertices are the face's
// first `face_vertices`, then the body vertices the face does not replace (`body_vertex`), then
// the centres of the body polygons at the seam that the face's finer boundary splits (each the
// mean of its polygon's vertices, so that the mesh has no T-junction and no crack).
struct CharacterTopology {
  int face_vertices = 0;                    // n: the face level's vertices (the first of the face)
  std::vector<int> body_vertex;             // #R body vertices after the face's, ascending
  std::vector<std::vector<int>> centre_of;  // #S polygons (character indices) of the seam centres
  std::vector<std::vector<int>> F;          // the mesh's polygons over n + #R + #S vertices
  int vertex_count() const { return face_vertices + static_cast<int>(body_vertex.size() + centre_of.size()); }
};

// Appends the topology's seam centres to `x` (its first #face_vertices + #body_vertex values):
// each the mean of its polygon's values, so positions, displacements and texture coordinates
// alike follow their polygon.
template <class T>
void append_centres(const CharacterTopology& t, std::vector<T>* x) {
  for (const auto& p : t.centre_of) {
    T c = T::Zero();
    for (int v : p) c += (*x)[v] / static_cast<double>(p.size());
    x->push_back(c);
  }
}

// The mesh of `model`'s character around the face polygons `face_F` (the model's faces, or a
// coarser level of them) over the first `face_vertices` face vertices. The model must have a
// character.
CharacterTopology character_topology(const Model& model, const std::vector<std::vector<int>>& face_F,
                                     int face_vertices);

// The displacement field of the body from the mean face's body (docs/design.md#character-seam):
// the face's offsets on the face, the labels' body below the shoulders (60 mm below the
// clavicles' heads), and between them the field that minimizes |L^2 d|^2 (L the uniform
// Laplacian over the body's edges), so the neck blends the two smoothly. Made once per model
// (the factorization, the mean face's body, each joint's nearest body vertices); solving is a
// back substitution.
class BodyField {
 public:
  explicit BodyField(const CharacterRig& rig);
  // d (#B): `fixed_offset` (#B, used where the field is fixed: the face and below the fade)
  // extended over the rest.
  std::vector<Vec3> extend(const std::vector<Vec3>& fixed_offset) const;
  // The body and joints shaped for the model's mean labels, in the head frame: what d is from.
  const std::vector<Vec3>& mean_body() const { return mean_V_; }
  const std::vector<Vec3>& mean_joints() const { return mean_J_; }
  // A joint's share of d: the inverse-distance mean over its four nearest rest body vertices.
  Vec3 joint_offset(int joint, const std::vector<Vec3>& d) const;
  double neck_base_y() const { return neck_base_y_; }  // rest frame: the neck01 joint's height
  double fade_end_y() const { return fade_end_y_; }    // rest frame: below it the labels' body

 private:
  std::vector<int> slot_;                 // #B: the index among the free vertices, or -1 (fixed)
  Eigen::SparseMatrix<double> coupling_;  // #free by #B: -(L^2^T L^2) restricted (rows free, columns fixed)
  std::shared_ptr<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>> solver_;
  std::vector<Vec3> mean_V_, mean_J_;
  std::vector<std::array<std::pair<int, double>, 4>> joint_near_;  // #J: body vertex, weight (sum 1)
  double neck_base_y_ = 0, fade_end_y_ = 0;
};

// The body and joints of hm08 shaped for `labels` and put into the head frame as the corpus put
// its subjects: by the rigid motion that best carries the shaped head onto the template's (the
// macro targets also move and turn the head).
void aligned_body(const CharacterRig& rig, const CharacterLabels& labels, std::vector<Vec3>* V, std::vector<Vec3>* J);

// The labels of the editor's face: the model's mean labels moved by its semantic sliders (age,
// BMI and gender add; an ethnicity's slider s mixes s of that ethnicity alone into the mean's
// mix). `step` (may be empty) moves that one slider one unit further.
CharacterLabels character_labels(const Model& model, const Editor& editor, const std::string& step = "");

// The body and skeleton of the character for a face: positions in the head frame (mm).
struct CharacterPose {
  std::vector<Vec3> V;            // #C positions of the topology's vertices
  std::vector<Vec3> bone_head;    // #bones: where each bone's head sits
  std::vector<Vec3> body_offset;  // #B the field d from the mean face's body (docs/design.md#character-seam)
};

// `face` (#V, the model's face topology), placed into the body shaped for `labels`; the jaw bone at
// `jaw_joint` and the eyes at `eye_centre` (eye.L = eye_l, the subject's left, +x).
CharacterPose character_pose(const Model& model, const BodyField& field, const CharacterTopology& topology,
                             const std::vector<Vec3>& face, const CharacterLabels& labels, const Vec3& jaw_joint,
                             const std::array<Vec3, 2>& eye_centre);

// Up to four joint influences per vertex of the topology, normalized: MakeHuman's weights over
// the body; on the face the model's jaw weight takes the place of MakeHuman's head and facial bones
// (docs/design.md#character-skin). `jaw_weight`: #V of the face.
struct CharacterSkin {
  std::vector<std::array<int, 4>> joint;  // #C bone indices
  std::vector<std::array<float, 4>> weight;
};
CharacterSkin character_skin(const Model& model, const CharacterTopology& topology,
                             const std::vector<double>& jaw_weight);

// Texture coordinates of the topology's vertices: the model's on the face, the body's elsewhere.
std::vector<Vec2> character_uv(const Model& model, const CharacterTopology& topology);

// The eyeball proxy where the sculpted face puts the eye helpers: #P positions; `joint` gets the
// bone of each vertex (eye.L or eye.R).
std::vector<Vec3> eye_proxy_positions(const Model& model, const ExportedHead& head, std::vector<int>* joint);

// The skin's base colour (linear RGB) for the labels' ethnic mix (docs/design.md#character-skin).
Vec3 skin_colour(const CharacterLabels& labels);

}  // namespace facesculpt
