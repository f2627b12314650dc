// The ALM energy's residuals and their Jacobians with respect to per-patch updates
// (d theta, d t, d alpha): rotations update as R <- exp([d theta]x) R. Shared by every backend
// and by the tests that check it against numeric differentiation.
#pragma once

#include <functional>
#include <vector>

#include "solver/solver.h"

namespace facesculpt {

// The released samples' terms on the bones alone (docs/design.md#bone-inference), a quadratic
// in dc = c - c0:
//   sum_j |s_j r0_j + J_j dc|^2 = k0 + 2 g . dc + dc^T H dc,
// s_j^2 = w_A w_j (1 - scale_j) over the samples a drag released (scale_j < 1), r0_j the
// sample's residual with the skin `start` over its bone point and direction at c0, J_j =
// -s_j (Pb_j + d0_j Pn_j) with d0_j its thickness there. Zero without released samples.
//   points, normals  #samples bone points and directions at c0 (sample_on_bone)
struct ReleasedAnchors {
  Eigen::MatrixXd H;  // C x C
  Eigen::VectorXd g;  // C
  double k0 = 0;
};
ReleasedAnchors released_anchors(const Model& model, const ConstraintSet& constraints, const std::vector<Vec3>& points,
                                 const std::vector<Vec3>& normals, const std::vector<PatchParams>& start);

class AlmProblem {
 public:
  // kLeftOut: no overlap terms, for an assembly that takes the overlap per vertex (alm_assembly.h).
  enum class Overlap { kPairs, kLeftOut };
  AlmProblem(const Model& model, const BoneState& bones, const ConstraintSet& constraints,
             Overlap overlap = Overlap::kPairs);

  int patches() const { return static_cast<int>(model_.patches.size()); }
  int block_size() const { return 6 + model_.modes; }  // d theta, d t, d alpha
  int residual_count() const { return residual_count_; }

  // One residual block: k rows touching patch a, and patch b >= 0 for an overlap term.
  struct Term {
    enum Kind { kPosition, kProjection, kOverlap, kAnatomy, kTikhonov } kind;
    int a = -1, local_a = -1, b = -1, local_b = -1;
    int index = -1;  // constraint or sample index
  };
  const std::vector<Term>& terms() const { return terms_; }
  int term_rows(const Term& t) const;
  // r (k), Ja / Jb (k x block) w.r.t. the patches' updates, and the local vectors
  // u = U + D alpha of the predicted vertices (ua, ub), for backends with other parameterizations.
  void evaluate(const Term& t, const PatchParams& pa, const PatchParams* pb, Eigen::VectorXd* r, Eigen::MatrixXd* Ja,
                Eigen::MatrixXd* Jb, Vec3* ua = nullptr, Vec3* ub = nullptr) const;

  // Every residual block: r (k), Ja (k x block), Jb (k x block) (Jb empty unless b >= 0).
  using Visit =
      std::function<void(const Eigen::VectorXd& r, int a, const Eigen::MatrixXd& Ja, int b, const Eigen::MatrixXd& Jb)>;
  void for_each_residual(const std::vector<PatchParams>& params, const Visit& visit, bool jacobians = true) const;

  // Every term's energy, with the bones' terms (bone_energy) when they are unknowns.
  double energy(const std::vector<PatchParams>& params) const;

  // The bones as unknowns (ConstraintSet::bones, C = bone_count() > 0): the samples' bone
  // points and directions at coefficients c (they start at c0), the 3 x C Jacobian of an
  // anatomy term's residual, d r / d c = -s (Pb_j + d_j(alpha) Pn_j), and the terms on c
  // alone: the prior and the released samples' bone side, which reads the skin `start`
  // (anchor_released, before the first energy) as constants.
  int bone_count() const { return constraints_.bones.count(); }
  void set_bone_coefficients(const Eigen::VectorXd& c);
  void bone_jacobian(const Term& t, const PatchParams& pa, Eigen::MatrixXd* Jc) const;
  void anchor_released(const std::vector<PatchParams>& start);
  double bone_energy() const;  // 0 without bone unknowns
  // Hcc += the terms' C x C J^T J, gc += their J^T r.
  void add_bone_terms(Eigen::MatrixXd* Hcc, Eigen::VectorXd* gc) const;

  // Applies a stacked update dx (patches x block) to params.
  static void apply_update(const Eigen::VectorXd& dx, int block, std::vector<PatchParams>* params);

  // Dense residual vector and Jacobian, for tests on small problems.
  Eigen::VectorXd residual_vector(const std::vector<PatchParams>& params) const;
  Eigen::MatrixXd dense_jacobian(const std::vector<PatchParams>& params) const;

 private:
  double anatomy_sqrt_weight(int sample) const;  // sqrt(w_A s_j a_j)

  const Model& model_;
  const ConstraintSet& constraints_;
  // Vertex v's owners (patch, local index): owners_[owner_offset_[v] .. owner_offset_[v + 1]).
  std::vector<int> owner_offset_;  // #V + 1
  std::vector<std::pair<int, int>> owners_;
  std::vector<Vec3> bone_point_, bone_normal_;    // per anatomical sample, current bone
  std::vector<Vec3> bone_point0_, bone_normal0_;  // the same at c0 (bones as unknowns)
  Eigen::VectorXd bone_c_;                        // C: the current coefficients
  ReleasedAnchors anchors_;                       // the released samples' bone side
  std::vector<double> tikhonov_;                  // per patch and mode: sqrt weight
  std::vector<Term> terms_;
  int residual_count_ = 0;
};

}  // namespace facesculpt
