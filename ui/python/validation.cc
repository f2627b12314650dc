#include "validation.h"

#if FACESCULPT_HAVE_VULKAN
#include "vulkan_solver.h"
#include "vulkan_solver_testing.h"
#endif

namespace facesculpt::python {

const char* const kTermNames[kTermCount] = {"E_P", "E_M", "E_O", "E_A", "E_T"};

static_assert(AlmProblem::Term::kPosition == 0 && AlmProblem::Term::kProjection == 1 &&
              AlmProblem::Term::kOverlap == 2 && AlmProblem::Term::kAnatomy == 3 && AlmProblem::Term::kTikhonov == 4);

double EnergyTerms::total() const {
  double e = 0;
  for (double t : term) e += t;
  return e;
}

EnergyTerms energy_terms(const AlmProblem& problem, const std::vector<PatchParams>& P) {
  EnergyTerms e;
  Eigen::VectorXd r;
  for (const AlmProblem::Term& t : problem.terms()) {
    problem.evaluate(t, P[t.a], t.b >= 0 ? &P[t.b] : nullptr, &r, nullptr, nullptr);
    e.term[t.kind] += r.squaredNorm();
  }
  return e;
}

Linearization linearize(const AlmProblem& problem, const std::vector<PatchParams>& P) {
  const int n = problem.block_size();
  Linearization L;
  L.rows = problem.residual_count();
  L.cols = int64_t(problem.patches()) * n;
  L.r.reserve(L.rows);
  L.term.reserve(L.rows);
  Eigen::VectorXd r;
  Eigen::MatrixXd Ja, Jb;
  int64_t row = 0;
  for (const AlmProblem::Term& t : problem.terms()) {
    const PatchParams* pb = t.b >= 0 ? &P[t.b] : nullptr;
    problem.evaluate(t, P[t.a], pb, &r, &Ja, pb ? &Jb : nullptr);
    // An overlap block couples two distinct patches; were they one, its columns would add.
    if (pb && t.b == t.a) {
      Ja += Jb;
      pb = nullptr;
    }
    for (int i = 0; i < r.size(); ++i) {
      L.r.push_back(r[i]);
      L.term.push_back(int8_t(t.kind));
      for (int side = 0; side < (pb ? 2 : 1); ++side) {
        const Eigen::MatrixXd& J = side == 0 ? Ja : Jb;
        const int64_t col0 = int64_t(side == 0 ? t.a : t.b) * n;
        for (int j = 0; j < n; ++j) {
          L.row.push_back(row + i);
          L.col.push_back(col0 + j);
          L.value.push_back(J(i, j));
        }
      }
    }
    row += r.size();
  }
  return L;
}

NormalEquations flatten(const BlockSparseMatrix& H, const Eigen::VectorXd& g) {
  NormalEquations ne;
  ne.n = H.n;
  ne.patches = int(H.cols.size());
  for (size_t i = 0; i < H.cols.size(); ++i)
    for (size_t b = 0; b < H.cols[i].size(); ++b) {
      ne.block_row.push_back(int64_t(i));
      ne.block_col.push_back(H.cols[i][b]);
      const Eigen::MatrixXd& B = H.blocks[i][b];
      for (int r = 0; r < H.n; ++r)
        for (int c = 0; c < H.n; ++c) ne.blocks.push_back(B(r, c));
    }
  ne.g.assign(g.data(), g.data() + g.size());
  return ne;
}

NormalEquations cpu_normal_equations(const Model& model, const AlmProblem& problem,
                                     const std::vector<PatchParams>& params) {
  BlockSparseMatrix H = normal_equations_structure(model, problem.block_size());
  Eigen::VectorXd g;
  assemble_normal_equations(problem, params, &H, &g);
  return flatten(H, g);
}

#if FACESCULPT_HAVE_VULKAN
Result<NormalEquations> device_normal_equations(VulkanSolver* solver, const BoneState& bones,
                                                const ConstraintSet& constraints,
                                                const std::vector<PatchParams>& params) {
  if (auto st = solver->sync_params(params); !st) return st;
  VulkanSolverTesting hooks(solver);
  auto ne = hooks.assemble(bones, constraints);
  if (!ne) return ne;
  return flatten(ne->H, ne->g);
}

Result<double> device_energy(VulkanSolver* solver, const BoneState& bones, const ConstraintSet& constraints,
                             const std::vector<PatchParams>& params) {
  if (auto st = solver->sync_params(params); !st) return st;
  VulkanSolverTesting hooks(solver);
  return hooks.energy(bones, constraints);
}
#else
Result<NormalEquations> device_normal_equations(VulkanSolver*, const BoneState&, const ConstraintSet&,
                                                const std::vector<PatchParams>&) {
  return fail("this build has no Vulkan backend");
}
Result<double> device_energy(VulkanSolver*, const BoneState&, const ConstraintSet&, const std::vector<PatchParams>&) {
  return fail("this build has no Vulkan backend");
}
#endif

}  // namespace facesculpt::python
