#include "solver/ceres/ceres_solver.h"

#include <ceres/ceres.h>
#include <ceres/gradient_checker.h>

#include "solver/alm_problem.h"
#include "solver/gauss_newton.h"

namespace facesculpt {
namespace {

// SO(3) stored as a row-major 3 x 3 matrix; R [+] d = exp([d]x) R, as the CPU reference updates.
class RotationManifold : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 9; }
  int TangentSize() const override { return 3; }
  bool Plus(const double* x, const double* delta, double* out) const override {
    Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(x);
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> Y(out);
    const Vec3 d(delta[0], delta[1], delta[2]);
    const double a = d.norm();
    Y = (a > 0 ? Eigen::AngleAxisd(a, d / a).toRotationMatrix() : Eigen::Matrix3d::Identity()) * R;
    return true;
  }
  // d(exp([d]x) R)/dd_k at d = 0 is [e_k]x R.
  bool PlusJacobian(const double* x, double* jacobian) const override {
    Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R(x);
    Eigen::Map<Eigen::Matrix<double, 9, 3, Eigen::RowMajor>> J(jacobian);
    for (int k = 0; k < 3; ++k) {
      Eigen::Matrix3d E = Eigen::Matrix3d::Zero();
      Vec3 e = Vec3::Unit(k);
      E << 0, -e.z(), e.y(), e.z(), 0, -e.x(), -e.y(), e.x(), 0;
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> D = E * R;
      for (int i = 0; i < 9; ++i) J(i, k) = D.data()[i];
    }
    return true;
  }
  bool Minus(const double* y, const double* x, double* delta) const override {
    Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> Y(y), X(x);
    Eigen::AngleAxisd aa(Eigen::Matrix3d(Y * X.transpose()));
    Vec3 d = aa.angle() * aa.axis();
    for (int k = 0; k < 3; ++k) delta[k] = d[k];
    return true;
  }
  // The columns of PlusJacobian are orthogonal with squared norm 2: its pseudo-inverse.
  bool MinusJacobian(const double* x, double* jacobian) const override {
    double plus[27];
    PlusJacobian(x, plus);
    for (int k = 0; k < 3; ++k)
      for (int i = 0; i < 9; ++i) jacobian[k * 9 + i] = 0.5 * plus[i * 3 + k];
    return true;
  }
};

// One AlmProblem term; parameter blocks per patch: R (9), t (3), alpha (M).
class TermCost : public ceres::CostFunction {
 public:
  TermCost(const AlmProblem& p, const AlmProblem::Term& t, int modes) : problem_(p), term_(t), modes_(modes) {
    set_num_residuals(p.term_rows(t));
    const int patches = t.b >= 0 ? 2 : 1;
    for (int i = 0; i < patches; ++i) {
      mutable_parameter_block_sizes()->push_back(9);
      mutable_parameter_block_sizes()->push_back(3);
      mutable_parameter_block_sizes()->push_back(modes);
    }
  }
  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    PatchParams pa = unpack(x, 0), pb;
    if (term_.b >= 0) pb = unpack(x, 3);
    Eigen::VectorXd r;
    Eigen::MatrixXd Ja, Jb;
    Vec3 ua, ub;
    const bool jac = jacobians != nullptr;
    problem_.evaluate(term_, pa, term_.b >= 0 ? &pb : nullptr, &r, jac ? &Ja : nullptr,
                      jac && term_.b >= 0 ? &Jb : nullptr, &ua, &ub);
    Eigen::Map<Eigen::VectorXd>(residuals, r.size()) = r;
    if (!jac) return true;
    const int k = static_cast<int>(r.size());
    auto fill = [&](const Eigen::MatrixXd& J, const Vec3& u, double** out) {
      // r depends on R only through x = R u + t, and dr/dx = dr/dt: dr/dR_ij = dr/dt_i u_j.
      if (out[0]) {
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 9, Eigen::RowMajor>> JR(out[0], k, 9);
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) JR.col(3 * i + j) = J.col(3 + i) * u[j];
      }
      if (out[1])
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(out[1], k, 3) = J.middleCols<3>(3);
      if (out[2])
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(out[2], k, modes_) =
            J.rightCols(modes_);
    };
    if (term_.kind == AlmProblem::Term::kTikhonov) {
      // No dependence on R and t.
      if (jacobians[0]) std::fill(jacobians[0], jacobians[0] + 9 * k, 0.0);
      if (jacobians[1]) std::fill(jacobians[1], jacobians[1] + 3 * k, 0.0);
      if (jacobians[2])
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(jacobians[2], k, modes_) =
            Ja.rightCols(modes_);
      return true;
    }
    fill(Ja, ua, jacobians);
    if (term_.b >= 0) fill(Jb, ub, jacobians + 3);
    return true;
  }

 private:
  PatchParams unpack(double const* const* x, int first) const {
    PatchParams p;
    p.R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(x[first]);
    p.t = Eigen::Map<const Vec3>(x[first + 1]);
    p.alpha = Eigen::Map<const Eigen::VectorXd>(x[first + 2], modes_);
    return p;
  }
  const AlmProblem& problem_;
  AlmProblem::Term term_;
  int modes_;
};

}  // namespace

Result<SolveReport> CeresAlmSolver::solve(const Model& model, const BoneState& bones, const ConstraintSet& c,
                                          std::vector<PatchParams>* params, const SolveOptions& opt) {
  if (auto st = validate_fixed_bones(name(), model, bones, c); !st) return fail(st.error());
  const AlmProblem problem(model, bones, c);
  const int K = problem.patches(), M = model.modes;
  std::vector<std::array<double, 9>> R(K);
  std::vector<Vec3> t(K);
  std::vector<Eigen::VectorXd> alpha(K);
  for (int k = 0; k < K; ++k) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R[k].data()) = (*params)[k].R;
    t[k] = (*params)[k].t;
    alpha[k] = (*params)[k].alpha;
  }
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem cp(po);
  RotationManifold so3;
  for (int k = 0; k < K; ++k) {
    cp.AddParameterBlock(R[k].data(), 9, &so3);
    cp.AddParameterBlock(t[k].data(), 3);
    cp.AddParameterBlock(alpha[k].data(), M);
  }
  for (const auto& term : problem.terms()) {
    std::vector<double*> blocks{R[term.a].data(), t[term.a].data(), alpha[term.a].data()};
    if (term.b >= 0) {
      blocks.push_back(R[term.b].data());
      blocks.push_back(t[term.b].data());
      blocks.push_back(alpha[term.b].data());
    }
    cp.AddResidualBlock(new TermCost(problem, term, M), nullptr, blocks);
  }
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  if (linear_ == "sparse_normal_cholesky") {
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  } else if (linear_ == "cgnr") {
    so.linear_solver_type = ceres::CGNR;
    so.preconditioner_type = ceres::JACOBI;
    so.max_linear_solver_iterations = opt.max_pcg_iterations;
  } else if (linear_ == "dense_normal_cholesky") {
    so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  } else {
    return fail("ceres: unknown linear solver '" + linear_ + "'");
  }
  so.max_num_iterations = opt.max_iterations;
  so.function_tolerance = opt.relative_tolerance;
  so.gradient_tolerance = 1e-14;
  so.parameter_tolerance = 1e-12;
  so.num_threads = solve_threads(opt);  // the same count as the CPU reference (0: the cores)
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &cp, &summary);
  if (!summary.IsSolutionUsable()) return fail("ceres: " + summary.message);
  for (int k = 0; k < K; ++k) {
    (*params)[k].R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R[k].data());
    (*params)[k].t = t[k];
    (*params)[k].alpha = alpha[k];
  }
  SolveReport rep;
  // Ceres reports 1/2 |r|^2; the project's E is |r|^2.
  rep.initial_energy = 2 * summary.initial_cost;
  rep.final_energy = 2 * summary.final_cost;
  rep.gn_iterations = static_cast<int>(summary.iterations.size()) - 1;
  rep.pcg_iterations = summary.num_linear_solves;
  rep.unknowns = K * problem.block_size();
  rep.residuals = problem.residual_count();
  for (const auto& it : summary.iterations)
    if (it.step_is_successful && it.iteration > 0) rep.accepted_energies.push_back(2 * it.cost);
  return rep;
}

Result<double> ceres_jacobian_check(const Model& model, const BoneState& bones, const ConstraintSet& c,
                                    const std::vector<PatchParams>& params) {
  if (auto st = validate_fixed_bones("ceres", model, bones, c); !st) return fail(st.error());
  const AlmProblem problem(model, bones, c);
  const int M = model.modes;
  RotationManifold so3;
  ceres::NumericDiffOptions nd;
  nd.relative_step_size = 1e-7;
  double worst = 0;
  for (const auto& term : problem.terms()) {
    TermCost cost(problem, term, M);
    const int patches = term.b >= 0 ? 2 : 1;
    std::vector<const ceres::Manifold*> manifolds;
    std::vector<std::array<double, 9>> R(patches);
    std::vector<Vec3> t(patches);
    std::vector<Eigen::VectorXd> a(patches);
    std::vector<const double*> x;
    for (int i = 0; i < patches; ++i) {
      const PatchParams& p = params[i == 0 ? term.a : term.b];
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(R[i].data()) = p.R;
      t[i] = p.t;
      a[i] = p.alpha;
      manifolds.insert(manifolds.end(), {&so3, nullptr, nullptr});
    }
    for (int i = 0; i < patches; ++i) {
      x.push_back(R[i].data());
      x.push_back(t[i].data());
      x.push_back(a[i].data());
    }
    ceres::GradientChecker checker(&cost, &manifolds, nd);
    ceres::GradientChecker::ProbeResults results;
    checker.Probe(x.data(), 1e300, &results);  // the tolerance is ours: read the error below
    worst = std::max(worst, results.maximum_relative_error);
  }
  return worst;
}

}  // namespace facesculpt
