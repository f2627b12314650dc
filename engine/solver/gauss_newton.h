// The CPU reference solver (Eigen, double): Gauss-Newton on the ALM energy, normal equations as
// 11 x 11 blocks over the patch adjacency graph, block-Jacobi preconditioned conjugate
// gradients, Levenberg damping so that an accepted step never raises the energy.
#pragma once

#include <memory>

#include "solver/solver.h"

namespace facesculpt {

class AlmProblem;

// Block-sparse symmetric matrix over the patch graph: one dense n x n block per patch pair
// that shares a residual (the diagonal and the adjacency).
struct BlockSparseMatrix {
  int n = 0;                           // block size
  std::vector<std::vector<int>> cols;  // per block row: column patches, ascending
  std::vector<std::vector<Eigen::MatrixXd>> blocks;
  // With the bones as unknowns (C > 0), x = (patches' updates, c): their couplings in the
  // dense border and corner, [A B; B^T Cc]. Both empty otherwise.
  Eigen::MatrixXd border;             // K n x C
  Eigen::MatrixXd corner;             // C x C
  Eigen::MatrixXd& at(int i, int j);  // the block (i, j); must exist
};

// The structure of H for `model`: per patch its diagonal block and one per neighbour, zero.
BlockSparseMatrix normal_equations_structure(const Model& model, int block_size);

// H = J^T J and g = J^T r of `problem` at `params` (H must have the problem's structure).
void assemble_normal_equations(const AlmProblem& problem, const std::vector<PatchParams>& params, BlockSparseMatrix* H,
                               Eigen::VectorXd* g);

// Preconditioned CG on (A + mu diag(A)) x = b with the inverse damped diagonal blocks (and
// the corner, with the bones as unknowns) as preconditioner; returns the iterations used. It
// stops at |r| <= tolerance |b| or after max_iterations; *relative_residual (when given) is
// |r| / |b| where it stopped.
int pcg(const BlockSparseMatrix& A, double mu, const Eigen::VectorXd& b, Eigen::VectorXd* x, int max_iterations,
        double tolerance, double* relative_residual = nullptr);

// Rejects a schedule that could not converge: mu <= 0, decrease < 1, increase <= 1, NaN/Inf,
// max_rejections < 1. Both backends call it.
Status validate_levenberg(const LevenbergOptions& levenberg);

// The threads a solve runs on: options.threads, or the machine's cores for 0.
int solve_threads(const SolveOptions& options);

// How the CPU reference sums the overlap's blocks of H: from the moments, as the Vulkan kernels
// do (the default), or over the vertices, for validation (docs/design.md#overlap-moments).
enum class OverlapAssembly { kMoments, kPerVertex };

class GaussNewtonSolver : public Solver {
 public:
  explicit GaussNewtonSolver(OverlapAssembly overlap = OverlapAssembly::kMoments);
  ~GaussNewtonSolver() override;
  const char* name() const override { return "cpu"; }
  bool solves_bones() const override { return true; }
  // Energy and normal equations through AlmAssembly; the overlap topology, the structure of H
  // and the overlap's moments are kept between solves on one patch layout (a gesture's frames
  // build none of them). The moments are of the model last solved; one whose patch means
  // change in place (a bake) must be passed to model_changed, as to any backend.
  Result<SolveReport> solve(const Model& model, const BoneState& bones, const ConstraintSet& constraints,
                            std::vector<PatchParams>* params, const SolveOptions& options) override;
  Status model_changed(const Model& model) override;

 private:
  struct Layout;
  std::unique_ptr<Layout> layout_;
  OverlapAssembly overlap_;
};

}  // namespace facesculpt
