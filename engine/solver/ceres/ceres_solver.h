// Ceres Solver on the identical ALM problem: the same residual blocks (AlmProblem::evaluate),
// rotations on an SO(3) manifold, Levenberg-Marquardt with a choice of linear solver. The
// off-the-shelf peer the paper calls too slow, measured beside the CPU reference.
#pragma once

#include <string>

#include "solver/solver.h"

namespace facesculpt {

class CeresAlmSolver : public Solver {
 public:
  // linear_solver: "sparse_normal_cholesky", "cgnr" (Jacobi preconditioner), or
  // "dense_normal_cholesky".
  explicit CeresAlmSolver(std::string linear_solver = "sparse_normal_cholesky") : linear_(std::move(linear_solver)) {}
  const char* name() const override { return "ceres"; }
  Result<SolveReport> solve(const Model& model, const BoneState& bones, const ConstraintSet& constraints,
                            std::vector<PatchParams>* params, const SolveOptions& options) override;

 private:
  std::string linear_;
};

// Checks every residual block's analytic Jacobian (the one both backends use) against Ceres'
// numeric differentiation (ceres::GradientChecker, central differences, on the SO(3) manifold)
// at `params`. Returns the largest relative error over all blocks and parameters.
Result<double> ceres_jacobian_check(const Model& model, const BoneState& bones, const ConstraintSet& constraints,
                                    const std::vector<PatchParams>& params);

}  // namespace facesculpt
