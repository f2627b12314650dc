// The anatomical local model (docs/design.md#parameters, paper §3.1): what `facesculpt build`
// writes and the solvers, the sculpting core and the studio read. Shapes: n = a patch's vertex
// count, M = modes.
#pragma once

#include <Eigen/Dense>
#include <map>
#include <string>
#include <vector>

#include "mesh.h"
#include "model/character_rig.h"
#include "model/expression.h"
#include "model/helper_mesh.h"

namespace facesculpt {

struct Patch {
  std::vector<int> vertices;     // n face vertices, ascending
  std::vector<double> weight;    // n blending weights (a vertex's weights over its patches sum to 1)
  std::vector<int> neighbours;   // patches sharing a vertex, ascending
  Vec3 centroid = Vec3::Zero();  // of the mean patch shape, head frame
  Eigen::MatrixXd mean;          // n x 3: U_i, relative to the centroid
  Eigen::MatrixXd modes;         // 3n x M: D_i, rows (x0, y0, z0, x1, ...), orthonormal columns
  Eigen::VectorXd variance;      // M: variance of each mode over the corpus (mm^2)
  double variance_captured = 0;  // fraction of the patch's total variance in its M modes
};

// The unit of AnatomicalSample::weight (mm^2): lambda_A weighs this much skin like one sample.
// About the skin one sample stood for on the default model when every sample weighed 1 (107,800
// mm^2 over 871 samples), so that the paper's weights keep their overall strength there
// (docs/design.md#anatomy-weight).
inline constexpr double kAnatomyUnitArea = 125.0;

// A skin vertex over bone, seen from one patch that holds it (E_A: docs/design.md#energy).
struct AnatomicalSample {
  int vertex = -1, patch = -1, local = -1;  // face vertex; patch; its index within the patch
  int bone = 0;                             // 0 skull, 1 jaw
  int triangle = -1;                        // bone triangle of the nearest point on the mean bone
  Vec3 barycentric = Vec3::Zero();
  Vec3 normal = Vec3::Zero();  // bone-to-skin direction on the mean (unit, head frame)
  Vec3 frame = Vec3::Zero();   // that direction in the triangle's frame (e1, e2, n):
                               // e1 along edge ab, n the outward normal, e2 = n x e1
  double thickness = 0;        // mean face's skin thickness along it (mm)
  // The share of E_A this sample carries: the skin area it stands for (its site's cell, split over
  // the patches that hold the vertex) in units of kAnatomyUnitArea (docs/design.md#anatomy-weight).
  double weight = 1;
  // Compressed subspace: per patch mode k, the changes that the sparse combination of corpus
  // subjects expressing mode k brings to thickness, bone point and bone normal.
  Eigen::VectorXd d_thickness;        // M
  Eigen::MatrixXd d_point, d_normal;  // 3 x M
  // Set by baking (not stored in model files): the residual left against the bone at the bake,
  // in the triangle's frame (e1, e2, n), added to the bone point so that it turns with the bone.
  Vec3 offset = Vec3::Zero();
};

struct BoneModel {
  std::string name;        // "skull" or "jaw"
  std::vector<Vec3> mean;  // #B
  std::vector<Triangle> triangles;
  Eigen::MatrixXd modes;     // 3#B x Kb, orthonormal
  Eigen::VectorXd variance;  // Kb (mm^2)
  Eigen::Matrix3d rest_rotation = Eigen::Matrix3d::Identity();
  Vec3 rest_translation = Vec3::Zero();
  Vec3 pivot = Vec3::Zero();  // rotation centre of the rigid pose (jaw: condyles)
};

// A semantic differential (docs/design.md#semantic, paper §4.2): per unit of the feature, the
// change of every vertex.
struct SemanticDirection {
  std::string name;       // age, bmi, gender, african, asian, caucasian
  std::string unit;       // "year", "kg/m^2", "fraction"
  double lo = 0, hi = 0;  // range seen in the corpus (for the feature's unit)
  std::vector<Vec3> face, skull, jaw;
};

struct Model {
  // 2 added the texture coordinates and the helper meshes, 3 the character; files of versions
  // 1 and 2 still load (without them: their exports are the head alone).
  static constexpr int kFormatVersion = 3;
  static constexpr int kOldestFormatVersion = 1;
  std::vector<Vec3> mean_face;           // #V
  std::vector<std::vector<int>> faces;   // quads (or polygons)
  std::vector<Vec2> uv;                  // #V texture coordinates (u, v), or empty: none known
  std::vector<Vec3> normals;             // #V
  std::map<std::string, int> landmarks;  // name -> vertex
  std::vector<int> mirror;               // #V: the vertex at the mirrored position
  int modes = 0;                         // M
  int subdivisions = 0;
  uint64_t seed = 0;
  std::vector<Patch> patches;     // K
  std::vector<int> patch_mirror;  // K: the patch that is each one's mirror image (itself
                                  // on the midline); empty: an asymmetric model
  std::vector<AnatomicalSample> samples;
  BoneModel skull, jaw;
  std::vector<SemanticDirection> semantics;
  std::vector<HelperMesh> helpers;      // eyes, teeth, tongue (may be empty)
  std::vector<Expression> expressions;  // ARKit shapes on mean_face (may be empty)
  CharacterRig character;               // the whole character around the face (may be empty)
  std::vector<std::string> training_ids, holdout_ids;
};

}  // namespace facesculpt
