// The ALM energy's residuals and their Jacobians with respect to per-patch updates
// (d theta, d t, d alpha): rotations update as R <- exp([d theta]x) R. Shared by every backend
// and by the tests that check it against numeric differentiation.
#pragma once

#include <functional>
#include <vector>

#include "solver/solver.h"

namespace facesculpt {

class AlmProblem {
 public:
  AlmProblem(const Model& model, const BoneState& bones, const ConstraintSet& constraints);

  int patches() const { return static_cast<int>(model_.patches.size()); }
  int block_size() const { return 6 + model_.modes; }  // d theta, d t, d alpha
  int residual_count() const { return residual_count_; }

  // A residual block of k rows touching patch a (and patch b >= 0 for overlap terms):
  // r (k), Ja (k x block), Jb (k x block).
  using Visit = std::function<void(const Eigen::VectorXd& r, int a, const Eigen::MatrixXd& Ja, int b,
                                   const Eigen::MatrixXd& Jb)>;
  void for_each_residual(const std::vector<PatchParams>& params, const Visit& visit, bool jacobians = true) const;

  double energy(const std::vector<PatchParams>& params) const;

  // Applies a stacked update dx (patches x block) to params.
  static void apply_update(const Eigen::VectorXd& dx, int block, std::vector<PatchParams>* params);

  // Dense residual vector and Jacobian, for tests on small problems.
  Eigen::VectorXd residual_vector(const std::vector<PatchParams>& params) const;
  Eigen::MatrixXd dense_jacobian(const std::vector<PatchParams>& params) const;

 private:
  const Model& model_;
  const ConstraintSet& constraints_;
  std::vector<std::vector<std::pair<int, int>>> owners_;  // vertex -> (patch, local index)
  std::vector<Vec3> bone_point_, bone_normal_;            // per anatomical sample, current bone
  std::vector<double> tikhonov_;                          // per patch and mode: sqrt weight
  int residual_count_ = 0;
};

}  // namespace facesculpt
