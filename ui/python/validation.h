// The Python module's validation hooks (docs/python.md#validation), without Python: what the
// CPU reference (engine/solver/alm_problem, gauss_newton) and the Vulkan backend's test hooks
// (compute/vulkan_solver_testing.h) compute for one state (model, bones, constraints,
// parameters), as flat arrays that the bindings hand to NumPy unchanged.
//
// Unknowns are stacked per patch, N = 6 + M each: (d theta, d t, d alpha), column k N + j
// (docs/design.md#solver). Rows are AlmProblem's residual blocks in their order
// (docs/design.md#energy): every E_P target once per patch that holds its vertex, E_M likewise,
// one E_O block per pair of owners of a vertex, one E_A block per sample, one E_T block per patch.
#pragma once

#include <cstdint>
#include <vector>

#include "result.h"
#include "solver/alm_problem.h"
#include "solver/gauss_newton.h"

namespace facesculpt {

class VulkanSolver;  // complete only in builds with Vulkan

namespace python {

// Term codes, in docs/design.md#energy's order of AlmProblem::Term::Kind: E_P, E_M, E_O, E_A, E_T.
constexpr int kTermCount = 5;
extern const char* const kTermNames[kTermCount];

// E per term (no factor 1/2, as AlmProblem::energy); their sum is E.
struct EnergyTerms {
  double term[kTermCount] = {0, 0, 0, 0, 0};
  double total() const;
};
EnergyTerms energy_terms(const AlmProblem& problem, const std::vector<PatchParams>& params);

// J (rows x cols, COO: every entry of every block's dense k x N Jacobian, zeros included; no
// (row, col) twice) and r, with the term code of each row.
struct Linearization {
  int64_t rows = 0, cols = 0;
  std::vector<int64_t> row, col;
  std::vector<double> value;
  std::vector<double> r;
  std::vector<int8_t> term;
};
Linearization linearize(const AlmProblem& problem, const std::vector<PatchParams>& params);

// H = J^T J as its B blocks (block row, block column, N x N row-major values; both triangles,
// rows ascending, columns ascending within a row) and g = J^T r (K N).
struct NormalEquations {
  int n = 0, patches = 0;
  std::vector<int64_t> block_row, block_col;
  std::vector<double> blocks;  // B N N
  std::vector<double> g;
};
NormalEquations flatten(const BlockSparseMatrix& H, const Eigen::VectorXd& g);
// The CPU reference's assembly (assemble_normal_equations).
NormalEquations cpu_normal_equations(const Model& model, const AlmProblem& problem,
                                     const std::vector<PatchParams>& params);

// The device's H and g (VulkanSolverTesting::assemble, float32) and its energy at `params`,
// which it uploads unless the device holds them already; the device's parameters are `params`
// afterwards. Fail in a build without Vulkan.
Result<NormalEquations> device_normal_equations(VulkanSolver* solver, const BoneState& bones,
                                                const ConstraintSet& constraints,
                                                const std::vector<PatchParams>& params);
Result<double> device_energy(VulkanSolver* solver, const BoneState& bones, const ConstraintSet& constraints,
                             const std::vector<PatchParams>& params);

}  // namespace python
}  // namespace facesculpt
