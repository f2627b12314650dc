// The CPU reference solve: analytic Jacobians against numeric differentiation, recovery of a
// known parameter set, monotone energy, warm starts, and constraint validation.
#include <gtest/gtest.h>

#include <random>

#include "model/corpus_reader.h"
#include "model/model_builder.h"
#include "solver/alm_problem.h"
#if FACESCULPT_HAVE_CERES
#include "solver/ceres/ceres_solver.h"
#endif
#include "bench/scenarios.h"
#include "solver/gauss_newton.h"
#include "solver_fixtures.h"

namespace facesculpt {
namespace {

class SolverTest : public ::testing::Test {
 protected:
  // Two models of the fixture corpus: 20 patches (small enough for dense Jacobians) and 120
  // (patches the size of a nose, for edits).
  static void SetUpTestSuite() {
    auto c = read_corpus(TEST_CORPUS_DIR);
    ASSERT_TRUE(c.ok()) << c.error();
    BuildOptions o;
    o.patches = 20;
    auto m = build_model(*c, o);
    ASSERT_TRUE(m.ok()) << m.error();
    model_ = new Model(std::move(*m));
    o.patches = 120;
    auto fine = build_model(*c, o);
    ASSERT_TRUE(fine.ok()) << fine.error();
    fine_ = new Model(std::move(*fine));
  }
  static void TearDownTestSuite() {
    delete model_;
    delete fine_;
  }

  static std::vector<PatchParams> jittered(uint32_t seed) { return testing::jittered_params(*model_, seed); }
  static ConstraintSet some_constraints(uint32_t seed) { return testing::mixed_constraints(*model_, seed); }

  // A direct edit (docs/design.md#edit-ops): the nose tip dragged 10 mm forward, 5% of the vertices beyond 40 mm
  // held where they are.
  static ConstraintSet nose_drag(const Model& m, double mm) {
    ConstraintSet c;
    const int tip = m.landmarks.at("nose_tip");
    c.positions.push_back({tip, m.mean_face[tip] + Vec3(0, 0, mm), 1.0});
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(0, 1);
    for (size_t v = 0; v < m.mean_face.size(); ++v)
      if ((m.mean_face[v] - m.mean_face[tip]).norm() > 40 && u(rng) < 0.05)
        c.positions.push_back({static_cast<int>(v), m.mean_face[v], 1.0});
    c.weights = {0, 30, 0.8, 500, 1e-3};
    return c;
  }

  static Model* model_;
  static Model* fine_;
};
Model* SolverTest::model_ = nullptr;
Model* SolverTest::fine_ = nullptr;

TEST_F(SolverTest, JacobianOfEachTermMatchesNumericDifferentiation) {
  BoneState bones = rest_bones(*model_);
  for (Vec3& v : bones.jaw) v += Vec3(0, 0, 2);  // the jaw moved forward a little
  const auto params = jittered(3);
  const char* names[] = {"position", "projection", "overlap", "anatomy", "tikhonov"};
  for (int term = 0; term < 5; ++term) {
    ConstraintSet c = some_constraints(5);
    EnergyWeights w{0, 0, 0, 0, 0};
    double* which[] = {&w.position, &w.projection, &w.overlap, &w.anatomy, &w.tikhonov};
    *which[term] = term == 4 ? 1.0 : 2.0;
    c.weights = w;
    AlmProblem problem(*model_, bones, c);
    const Eigen::MatrixXd J = problem.dense_jacobian(params);
    const int n = problem.block_size();
    double worst = 0, scale = 1e-12;
    for (int col = 0; col < J.cols(); ++col) {
      const double h = 1e-6;
      Eigen::VectorXd dx = Eigen::VectorXd::Zero(J.cols());
      dx[col] = h;
      auto plus = params, minus = params;
      AlmProblem::apply_update(dx, n, &plus);
      AlmProblem::apply_update(-dx, n, &minus);
      Eigen::VectorXd numeric = (problem.residual_vector(plus) - problem.residual_vector(minus)) / (2 * h);
      worst = std::max(worst, (numeric - J.col(col)).cwiseAbs().maxCoeff());
      scale = std::max(scale, J.col(col).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worst / scale, 1e-6) << names[term] << ": max |J - numeric| " << worst << " against " << scale;
  }
}

TEST_F(SolverTest, RecoversAKnownRigidMotionOfTheMeanFace) {
  // Truth: the whole mean face turned by 8 degrees and moved 4 mm; every patch agrees.
  const Eigen::Matrix3d Rg = Eigen::AngleAxisd(8 * M_PI / 180, Vec3(0.3, 1, 0.1).normalized()).toRotationMatrix();
  const Vec3 tg(2, -3, 1.5);
  ConstraintSet c;
  for (size_t v = 0; v < model_->mean_face.size(); ++v)
    c.positions.push_back({static_cast<int>(v), Rg * model_->mean_face[v] + tg, 1.0});
  c.weights.anatomy = 0;  // the bones did not move with it
  auto params = rest_params(*model_);
  GaussNewtonSolver solver;
  auto rep = solver.solve(*model_, rest_bones(*model_), c, &params, {});
  ASSERT_TRUE(rep.ok()) << rep.error();
  EXPECT_LT(rep->final_energy, 1e-6 * rep->initial_energy);
  for (size_t k = 0; k < params.size(); ++k) {
    EXPECT_LT(Eigen::AngleAxisd(params[k].R * Rg.transpose()).angle(), 1e-3) << "patch " << k;
    EXPECT_LT((params[k].t - (Rg * model_->patches[k].centroid + tg)).norm(), 1e-2) << "patch " << k;
    EXPECT_LT(params[k].alpha.norm(), 1e-2) << "patch " << k;
  }
}

TEST_F(SolverTest, EnergyNeverRisesOverAcceptedSteps) {
  const Model& m = *fine_;
  BoneState bones = rest_bones(m);
  ConstraintSet c = nose_drag(m, 10);
  auto params = rest_params(m);
  GaussNewtonSolver solver;
  auto first = solver.solve(m, bones, c, &params, {});
  ASSERT_TRUE(first.ok()) << first.error();
  ASSERT_GE(first->accepted_energies.size(), 2u);
  double prev = first->initial_energy;
  for (double e : first->accepted_energies) {
    EXPECT_LE(e, prev);
    prev = e;
  }
  EXPECT_LT(first->final_energy, first->initial_energy);
  // The nose tip moves forward, held back by the bone under the nasal dorsum (E_A at the
  // paper's weight 500 against 30 for the drag); without E_A it follows nearly all the way.
  const int tip = m.landmarks.at("nose_tip");
  const double moved = blend(m, params)[tip].z() - m.mean_face[tip].z();
  EXPECT_GT(moved, 0.5);
  auto free_params = rest_params(m);
  ConstraintSet no_bone = c;
  no_bone.weights.anatomy = 0;
  ASSERT_TRUE(solver.solve(m, bones, no_bone, &free_params, {}).ok());
  EXPECT_GT(blend(m, free_params)[tip].z() - m.mean_face[tip].z(), std::max(8.0, moved));
}

// The Levenberg schedule comes from SolveOptions::levenberg: a large initial mu shortens the
// first step (H + mu diag(H) grows, dx shrinks roughly as 1 / (1 + mu)), and a schedule that
// cannot converge is refused.
TEST_F(SolverTest, HonoursTheLevenbergSchedule) {
  const Model& m = *model_;
  const BoneState bones = rest_bones(m);
  const ConstraintSet c = nose_drag(m, 10);
  const AlmProblem problem(m, bones, c);
  GaussNewtonSolver solver;
  auto one_step = [&](const LevenbergOptions& lm) {
    SolveOptions o;
    o.max_iterations = 1;
    o.levenberg = lm;
    auto p = rest_params(m);
    auto r = solver.solve(m, bones, c, &p, o);
    EXPECT_TRUE(r.ok()) << r.error();
    return problem.energy(p);
  };
  const double e0 = problem.energy(rest_params(m));
  const double e_default = one_step({});
  LevenbergOptions damped;
  damped.initial_mu = 30;
  const double e_damped = one_step(damped);
  EXPECT_LT(e_default, e0);
  EXPECT_LT(e_damped, e0);  // still a decrease: accepted
  EXPECT_GT(e_damped - e_default, 0.05 * (e0 - e_default)) << "default " << e_default << " damped " << e_damped;
  SolveOptions o;
  auto p = rest_params(m);
  for (LevenbergOptions bad : {LevenbergOptions{0, 3, 8, 1e-8, 10}, LevenbergOptions{1e-4, 0.5, 8, 1e-8, 10},
                               LevenbergOptions{1e-4, 3, 1, 1e-8, 10}, LevenbergOptions{1e-4, 3, 8, 1e-8, 0}}) {
    o.levenberg = bad;
    EXPECT_FALSE(solver.solve(m, bones, c, &p, o).ok());
  }
}

// A step shortened by heavy damping gains little because it is short; the solve must go on
// (mu falls with each acceptance) and end where the default schedule ends, not after step one.
TEST_F(SolverTest, ADampedStepIsNotTakenForConvergence) {
  const Model& m = *model_;
  const BoneState bones = rest_bones(m);
  const ConstraintSet c = nose_drag(m, 10);
  GaussNewtonSolver solver;
  auto p_default = rest_params(m), p_damped = rest_params(m);
  auto r_default = solver.solve(m, bones, c, &p_default, {});
  SolveOptions heavy;
  heavy.levenberg.initial_mu = 1e6;  // the first steps are a millionth of the Gauss-Newton step
  heavy.levenberg.decrease = 100;
  auto r_damped = solver.solve(m, bones, c, &p_damped, heavy);
  ASSERT_TRUE(r_default.ok() && r_damped.ok());
  const double gain = r_default->initial_energy - r_default->final_energy;
  ASSERT_GT(gain, 0);
  EXPECT_GT(r_damped->gn_iterations, 3);
  EXPECT_LT(std::abs(r_damped->final_energy - r_default->final_energy), 1e-3 * gain)
      << "default " << r_default->final_energy << " damped " << r_damped->final_energy << " after "
      << r_damped->gn_iterations << " iterations";
  SolveOptions bad;
  bad.levenberg.min_mu = 0.1;  // would never let a small decrease count as convergence
  EXPECT_FALSE(solver.solve(m, bones, c, &p_damped, bad).ok());
}

// A 2D target whose vertex lies behind the camera cannot be projected: the solve is refused
// with a message, the parameters untouched; a target in front still solves.
TEST_F(SolverTest, AProjectionBehindTheCameraIsRefused) {
  const Model& m = *model_;
  ConstraintSet c = testing::mixed_constraints(m, 3);
  c.positions.clear();
  GaussNewtonSolver solver;
  auto params = rest_params(m);
  ASSERT_TRUE(solver.solve(m, rest_bones(m), c, &params, {}).ok());
  // The camera moved 850 mm forward, past the face: the targets' vertices are behind it.
  Eigen::Matrix4d inside = Eigen::Matrix4d::Identity();
  inside(2, 3) = 850;
  c.view_projection = c.view_projection * inside;
  params = rest_params(m);
  auto r = solver.solve(m, rest_bones(m), c, &params, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("behind the camera"), std::string::npos) << r.error();
  for (size_t k = 0; k < params.size(); ++k) EXPECT_EQ(params[k].t, rest_params(m)[k].t);
}

TEST_F(SolverTest, WarmStartConvergesInFewerIterations) {
  // The whole face turned by 30 degrees, then by 31: from the first result the second solve is
  // a small correction; from rest it is the whole turn again.
  auto turned = [&](double degrees) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(degrees * M_PI / 180, Vec3(0.3, 1, 0.1).normalized()).toRotationMatrix();
    ConstraintSet c;
    for (size_t v = 0; v < model_->mean_face.size(); ++v)
      c.positions.push_back({static_cast<int>(v), R * model_->mean_face[v], 1.0});
    c.weights.anatomy = 0;
    return c;
  };
  GaussNewtonSolver solver;
  auto params = rest_params(*model_);
  ASSERT_TRUE(solver.solve(*model_, rest_bones(*model_), turned(30), &params, {}).ok());
  auto cold = rest_params(*model_);
  auto w = solver.solve(*model_, rest_bones(*model_), turned(31), &params, {});
  auto k = solver.solve(*model_, rest_bones(*model_), turned(31), &cold, {});
  ASSERT_TRUE(w.ok() && k.ok());
  EXPECT_LT(w->gn_iterations, k->gn_iterations);
  EXPECT_LT(w->final_energy, 1e-6 * k->initial_energy);
  EXPECT_LT(k->final_energy, 1e-6 * k->initial_energy);
}

TEST_F(SolverTest, BadConstraintsAreRejectedBeforeAnySolve) {
  GaussNewtonSolver solver;
  auto params = rest_params(*model_);
  const auto before = params;
  auto expect_error = [&](ConstraintSet c, const std::string& needle) {
    auto r = solver.solve(*model_, rest_bones(*model_), c, &params, {});
    ASSERT_FALSE(r.ok()) << needle;
    EXPECT_NE(r.error().find(needle), std::string::npos) << r.error();
    for (size_t k = 0; k < params.size(); ++k) EXPECT_EQ(params[k].t, before[k].t);  // untouched
  };
  ConstraintSet c;
  c.positions.push_back({static_cast<int>(model_->mean_face.size()), Vec3::Zero(), 1});
  expect_error(c, "out of range");
  c.positions = {{0, Vec3(NAN, 0, 0), 1}};
  expect_error(c, "NaN");
  c.positions = {{0, Vec3(0, std::numeric_limits<double>::infinity(), 0), 1}};
  expect_error(c, "Inf");
  c.positions = {{0, Vec3::Zero(), -1}};
  expect_error(c, "negative weight");
  ConstraintSet empty;
  empty.weights.anatomy = 0;
  expect_error(empty, "empty");
}

#if FACESCULPT_HAVE_CERES  // the agreement tests need the Ceres peer in the build
TEST_F(SolverTest, JacobiansAgreeWithCeresNumericDifferentiation) {
  BoneState bones = rest_bones(*model_);
  for (Vec3& v : bones.jaw) v += Vec3(0, 0, 2);
  ConstraintSet c = some_constraints(7);
  c.weights = {10, 30, 0.8, 500, 1e-3};
  auto worst = ceres_jacobian_check(*model_, bones, c, jittered(9));
  ASSERT_TRUE(worst.ok()) << worst.error();
  EXPECT_LT(*worst, 1e-5);
}

TEST_F(SolverTest, CpuReferenceAndCeresReachTheSameEnergyOnEachScenario) {
  for (const char* name : {"direct", "semantic", "anatomical"}) {
    auto sc = make_scenario(*fine_, name);
    ASSERT_TRUE(sc.ok()) << sc.error();
    auto a = rest_params(*fine_), b = rest_params(*fine_);
    GaussNewtonSolver cpu;
    CeresAlmSolver ceres;
    auto ra = cpu.solve(*fine_, sc->bones, sc->constraints, &a, {});
    auto rb = ceres.solve(*fine_, sc->bones, sc->constraints, &b, {});
    ASSERT_TRUE(ra.ok() && rb.ok()) << name;
    EXPECT_NEAR(ra->initial_energy, rb->initial_energy, 1e-9 * ra->initial_energy) << name;
    EXPECT_LT(ra->final_energy, ra->initial_energy) << name;
    EXPECT_NEAR(ra->final_energy, rb->final_energy, 0.01 * rb->final_energy) << name;
  }
}
#endif

}  // namespace
}  // namespace facesculpt
