// The Vulkan backend on lavapipe with the Khronos validation layer on (any message fails the
// test): each kernel against the CPU reference on the same data, whole solves against the CPU
// solve, replayed command buffers, the bytes each solve moves, and bad input.
#include "vulkan_solver.h"

#include <gtest/gtest.h>

#include <cstdlib>

#include "bench/gesture.h"
#include "bench/scenarios.h"
#include "editor/editor.h"
#include "editor/view.h"
#include "fixture_model.h"
#include "solver/alm_assembly.h"
#include "solver/alm_problem.h"
#include "solver/bone_fit.h"
#include "solver/gauss_newton.h"
#include "solver_fixtures.h"
#include "vulkan_interposer.h"
#include "vulkan_solver_testing.h"

namespace facesculpt {
namespace {

// The validation layer is on unless FACESCULPT_NO_VALIDATION is set: tools/gpu-check sets it on
// a GPU machine without the layer installed, and says so.
bool validation_wanted() { return std::getenv("FACESCULPT_NO_VALIDATION") == nullptr; }

class VulkanSolverTest : public ::testing::TestWithParam<int> {
 protected:
  static void SetUpTestSuite() {
    auto m = testing::fixture_model();
    ASSERT_TRUE(m.ok()) << m.error();
    model_ = new Model(std::move(*m));
  }
  static void TearDownTestSuite() { delete model_; }

  // lanes: 0 = the device's choice (lavapipe: the subgroup size), 64 = the GPU shape.
  void SetUp() override {
    ContextOptions co;
    co.validation = validation_wanted();
    auto ctx = VulkanContext::create(co);
    ASSERT_TRUE(ctx.ok()) << ctx.error();
    context_ = std::move(*ctx);
    VulkanSolverOptions vo;
    vo.lanes = GetParam();
    auto s = VulkanSolver::create(context_.get(), *model_, vo);
    ASSERT_TRUE(s.ok()) << s.error();
    solver_ = std::move(*s);
    hooks_ = std::make_unique<VulkanSolverTesting>(solver_.get());
  }
  // The same ops through an editor on the CPU reference and one on this device (seed 3), each
  // expected to succeed.
  struct OnBoth {
    GaussNewtonSolver cpu;
    std::unique_ptr<VulkanSolver> device;
    std::unique_ptr<Editor> on_cpu, on_gpu;
  };
  std::unique_ptr<OnBoth> on_both(const std::vector<EditOp>& ops) {
    auto b = std::make_unique<OnBoth>();
    b->on_cpu = std::make_unique<Editor>(*model_, 3);
    b->on_gpu = std::make_unique<Editor>(*model_, 3);
    auto vs = VulkanSolver::create(context_.get(), b->on_gpu->model(), VulkanSolverOptions{false, GetParam()});
    EXPECT_TRUE(vs.ok()) << vs.error();
    if (!vs) return b;
    b->device = std::move(*vs);
    b->on_cpu->set_solver(&b->cpu);
    b->on_gpu->set_solver(b->device.get());
    for (Editor* e : {b->on_cpu.get(), b->on_gpu.get()})
      for (const EditOp& op : ops) {
        auto r = e->apply(op);
        EXPECT_TRUE(r.ok()) << r.error();
      }
    return b;
  }

  // This test's device adopted through host Id's proc-addr (tests/vulkan_interposer.h).
  template <int Id>
  std::unique_ptr<VulkanContext> through_host() {
    VulkanContext::External e{context_->instance(), context_->physical_device(),
                              context_->device(),   context_->queue_family(),
                              context_->queue(),    testing::Interposer<Id>::proc_addr()};
    auto c = VulkanContext::adopt(e);
    EXPECT_TRUE(c.ok()) << c.error();
    return c ? std::move(*c) : nullptr;
  }

  void TearDown() override {
    hooks_.reset();
    solver_.reset();
    if (context_) {
      EXPECT_EQ(context_->validation_messages(), 0) << context_->last_validation_message();
      context_.reset();
    }
  }

  static std::vector<PatchParams> jittered(uint32_t seed) { return testing::jittered_params(*model_, seed, 0.03, 0.5); }
  static ConstraintSet some_constraints(uint32_t seed) { return testing::mixed_constraints(*model_, seed); }

  static double rms(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
    double s = 0;
    for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]).squaredNorm();
    return std::sqrt(s / a.size());
  }

  static Model* model_;
  std::unique_ptr<VulkanContext> context_;
  std::unique_ptr<VulkanSolver> solver_;
  std::unique_ptr<VulkanSolverTesting> hooks_;
};
Model* VulkanSolverTest::model_ = nullptr;

TEST_P(VulkanSolverTest, EnergyAndBlendMatchTheCpuReference) {
  const auto params = jittered(5);
  const ConstraintSet c = some_constraints(6);
  const BoneState bones = rest_bones(*model_);
  ASSERT_TRUE(solver_->set_params(params).ok());
  auto e = hooks_->energy(bones, c);
  ASSERT_TRUE(e.ok()) << e.error();
  const double cpu = AlmProblem(*model_, bones, c).energy(params);
  EXPECT_NEAR(*e, cpu, 1e-4 * cpu);
  std::vector<Vec3> normals;
  auto face = solver_->read_face(&normals);
  ASSERT_TRUE(face.ok()) << face.error();
  const auto X = blend(*model_, params);
  EXPECT_LT(rms(*face, X), 1e-4);  // mm
  const auto n = vertex_normals(X, model_->faces);
  double worst = 0;
  for (size_t v = 0; v < n.size(); ++v) worst = std::max(worst, (normals[v] - n[v]).norm());
  EXPECT_LT(worst, 1e-3);
}

TEST_P(VulkanSolverTest, NormalEquationsMatchTheCpuReference) {
  const auto params = jittered(7);
  const ConstraintSet c = some_constraints(8);
  const BoneState bones = rest_bones(*model_);
  ASSERT_TRUE(solver_->set_params(params).ok());
  auto gpu = hooks_->assemble(bones, c);
  ASSERT_TRUE(gpu.ok()) << gpu.error();
  const AlmProblem problem(*model_, bones, c);
  BlockSparseMatrix H = normal_equations_structure(*model_, problem.block_size());
  Eigen::VectorXd g;
  assemble_normal_equations(problem, params, &H, &g);
  double hmax = 0, herr = 0, worst_block = 0;
  ASSERT_EQ(gpu->H.cols, H.cols);
  const int n = problem.block_size();
  for (size_t i = 0; i < H.cols.size(); ++i)
    for (size_t b = 0; b < H.cols[i].size(); ++b) {
      const Eigen::MatrixXd& cpu = H.blocks[i][b];
      const Eigen::MatrixXd err = (gpu->H.blocks[i][b] - cpu).cwiseAbs();
      hmax = std::max(hmax, cpu.cwiseAbs().maxCoeff());
      herr = std::max(herr, err.maxCoeff());
      // Each 3 x 3 / 3 x M / M x M part (rotation, translation, modes) against its own size:
      // the device sums the overlap through moments, the CPU over the vertices.
      for (int r0 : {0, 3, 6})
        for (int c0 : {0, 3, 6}) {
          const int rn = r0 < 6 ? 3 : n - 6, cn = c0 < 6 ? 3 : n - 6;
          const double size = cpu.block(r0, c0, rn, cn).cwiseAbs().maxCoeff();
          if (size > 0) worst_block = std::max(worst_block, err.block(r0, c0, rn, cn).maxCoeff() / size);
        }
    }
  EXPECT_LT(herr, 1e-5 * hmax) << "H max " << hmax;
  EXPECT_LT(worst_block, 1e-4);
  // g sums residuals that nearly cancel (overlaps of 0.1 mm on coordinates of 100 mm), so
  // float32 keeps fewer of its digits.
  const double gmax = g.cwiseAbs().maxCoeff();
  EXPECT_LT((gpu->g - g).cwiseAbs().maxCoeff(), 2e-3 * gmax) << "g max " << gmax;

  // One and ten CG iterations from the same system.
  for (int iterations : {1, 10}) {
    Eigen::VectorXd x;
    pcg(H, 1e-4, -g, &x, iterations, 0);
    auto y = hooks_->pcg(1e-4, iterations);
    ASSERT_TRUE(y.ok()) << y.error();
    EXPECT_LT((*y - x).cwiseAbs().maxCoeff(), 2e-3 * x.cwiseAbs().maxCoeff()) << iterations << " iterations";
  }
}

// The device's PCG runs the iterations its tolerance asks for, as many as the CPU reference's
// on the same system, and its answer is that system's: llvmpipe ends every loop of an
// invocation once they have gone round 65,535 times in all, which with a row per invocation
// stopped every call after a few tens of iterations, whatever the tolerance (pcg.comp).
// The paper's 165 patches, so that the system and its loops have the default model's size.
TEST_P(VulkanSolverTest, ThePcgRunsTheIterationsItsToleranceAsks) {
  auto m = testing::fixture_model(165);
  ASSERT_TRUE(m.ok()) << m.error();
  VulkanSolverOptions vo;
  vo.lanes = GetParam();
  auto solver = VulkanSolver::create(context_.get(), *m, vo);
  ASSERT_TRUE(solver.ok()) << solver.error();
  VulkanSolverTesting hooks(solver->get());
  auto sc = make_scenario(*m, "anatomical");
  ASSERT_TRUE(sc.ok()) << sc.error();
  ASSERT_TRUE((*solver)->set_params(rest_params(*m)).ok());
  auto ne = hooks.assemble(sc->bones, sc->constraints);
  ASSERT_TRUE(ne.ok()) << ne.error();
  BlockSparseMatrix H = ne->H;
  std::printf("CG iterations per dispatch: %u, with the bones %u (0: no limit)\n", hooks.pcg_slice(false),
              hooks.pcg_slice(true));
  for (double tol : {1e-3, 1e-5}) {
    int used = 0;
    auto x = hooks.pcg(1e-4, 200, tol, &used);
    ASSERT_TRUE(x.ok()) << x.error();
    Eigen::VectorXd expected;
    const int cpu_used = pcg(H, 1e-4, -ne->g, &expected, 2000, tol);
    std::printf("tolerance %g: device %d CG iterations, cpu %d; relative difference %.3g\n", tol, used, cpu_used,
                (*x - expected).norm() / expected.norm());
    EXPECT_NEAR(used, cpu_used, 2 + 0.05 * cpu_used) << tol;
    EXPECT_LT((*x - expected).norm(), 1e-3 * expected.norm()) << tol;
  }
  {
    int used = 0;
    auto x = hooks.pcg(0.0, 400, 1e-30, &used);
    ASSERT_TRUE(x.ok()) << x.error();
    std::printf("mu 0, cap 400: device %d CG iterations\n", used);
    EXPECT_GT(used, 206);
  }
  // The same with the bones' coefficients as unknowns (the border, the corner, their Schur
  // complement in the preconditioner), on the CPU's assembly of the same system.
  const auto params = testing::jittered_params(*m, 11, 0.03, 0.5);
  ConstraintSet c = testing::released_constraints(*m, 12);
  const BoneState bones = testing::with_bone_unknowns(*m, &c);
  const Eigen::VectorXd at = testing::off_c0(c.bones);
  const OverlapTopology topo = overlap_topology(*m);
  AlmWorkspace w;
  AlmAssembly problem(*m, bones, c, topo, &w, 1);
  problem.anchor_released(params);
  problem.set_bone_coefficients(at);
  BlockSparseMatrix Hb = normal_equations_structure(*m, 6 + m->modes);
  Eigen::VectorXd gb;
  problem.normal_equations(params, &Hb, &gb);
  ASSERT_TRUE((*solver)->set_params(params).ok());
  ASSERT_TRUE(hooks.assemble(bones, c, &at).ok());
  // mu 1e-8: 20 iterations on the CPU at 1e-6, 50 at 1e-9. The row-per-invocation kernel
  // stopped at 9; with a bone column a round and invocation 0's substitutions, at 30 (its loops
  // over the NB bones spent llvmpipe's loop budget, pcg.comp).
  for (double tol : {1e-6, 1e-9}) {
    int used = 0;
    auto x = hooks.pcg(1e-8, 200, tol, &used);
    ASSERT_TRUE(x.ok()) << x.error();
    Eigen::VectorXd expected;
    const int cpu_used = pcg(Hb, 1e-8, -gb, &expected, 2000, tol);
    std::printf("bones, tolerance %g: device %d CG iterations, cpu %d; relative difference %.3g\n", tol, used, cpu_used,
                (*x - expected).norm() / expected.norm());
    // float32's recurred residual leaves the true one sooner with the bones: on the symmetric
    // fixture model 22 against 19 at 1e-6 and 50 against 45 at 1e-9 (the asymmetric one's were
    // within 2 + 5%).
    EXPECT_NEAR(used, cpu_used, 3 + 0.1 * cpu_used) << tol;
    EXPECT_LT((*x - expected).norm(), 1e-2 * expected.norm()) << tol;
  }
  // Calls that need more iterations than llvmpipe's loop budget lets one dispatch run (at 8
  // lanes the joint kernel's ends after 82 at these 165 patches, the other's after 208:
  // pcg.comp) run to their cap or converge, resumed over dispatches; one the driver cut short
  // would fail (the device flags it, pcg_stopped_well). Tolerance 1e-30: float32 reaches its
  // rounding first.
  for (int cap : {200, 400}) {
    int used = 0;
    auto x = hooks.pcg(0.0, cap, 1e-30, &used);
    ASSERT_TRUE(x.ok()) << x.error();
    std::printf("bones, mu 0, cap %d: device %d CG iterations\n", cap, used);
    EXPECT_GT(used, 77) << cap;
  }
}

// With the jaw opened 20 degrees (bone targets far from where the model learned them) the
// device's energy and normal equations are still the CPU reference's.
TEST_P(VulkanSolverTest, AnatomyMatchesTheCpuWithTheJawTurned) {
  const auto params = jittered(9);
  ConstraintSet c = some_constraints(10);
  BoneState bones = rest_bones(*model_);
  const Eigen::Matrix3d Q = Eigen::AngleAxisd(20 * M_PI / 180, Vec3::UnitX()).toRotationMatrix();
  for (Vec3& v : bones.jaw) v = Q * (v - model_->jaw.pivot) + model_->jaw.pivot;
  ASSERT_TRUE(solver_->set_params(params).ok());
  auto e = hooks_->energy(bones, c);
  ASSERT_TRUE(e.ok()) << e.error();
  const AlmProblem problem(*model_, bones, c);
  const double cpu = problem.energy(params);
  EXPECT_NEAR(*e, cpu, 1e-4 * cpu);
  auto gpu = hooks_->assemble(bones, c);
  ASSERT_TRUE(gpu.ok()) << gpu.error();
  BlockSparseMatrix H = normal_equations_structure(*model_, problem.block_size());
  Eigen::VectorXd g;
  assemble_normal_equations(problem, params, &H, &g);
  double hmax = 0, herr = 0;
  for (size_t i = 0; i < H.cols.size(); ++i)
    for (size_t b = 0; b < H.cols[i].size(); ++b) {
      hmax = std::max(hmax, H.blocks[i][b].cwiseAbs().maxCoeff());
      herr = std::max(herr, (gpu->H.blocks[i][b] - H.blocks[i][b]).cwiseAbs().maxCoeff());
    }
  EXPECT_LT(herr, 1e-5 * hmax) << "H max " << hmax;
  EXPECT_LT((gpu->g - g).cwiseAbs().maxCoeff(), 2e-3 * g.cwiseAbs().maxCoeff());
}

// A heavily damped first step is not convergence on the device either: the solve ends within
// float rounding of the default schedule's energy.
TEST_P(VulkanSolverTest, ADampedStepIsNotTakenForConvergence) {
  auto sc = make_scenario(*model_, "direct");
  ASSERT_TRUE(sc.ok());
  SolveOptions heavy;
  heavy.levenberg.initial_mu = 1e6;
  heavy.levenberg.decrease = 100;
  const AlmProblem problem(*model_, sc->bones, sc->constraints);
  auto p_default = rest_params(*model_), p_damped = rest_params(*model_);
  ASSERT_TRUE(solver_->solve(*model_, sc->bones, sc->constraints, &p_default, {}).ok());
  auto r = solver_->solve(*model_, sc->bones, sc->constraints, &p_damped, heavy);
  ASSERT_TRUE(r.ok()) << r.error();
  const double e0 = problem.energy(rest_params(*model_)), e_default = problem.energy(p_default);
  EXPECT_GT(r->gn_iterations, 3);
  EXPECT_LT(std::abs(problem.energy(p_damped) - e_default), 1e-2 * (e0 - e_default))
      << "default " << e_default << " damped " << problem.energy(p_damped);
}

// A projection behind the camera is infinite energy on the device too: refused, the
// parameters as they were.
TEST_P(VulkanSolverTest, AProjectionBehindTheCameraIsRefused) {
  ConstraintSet c = some_constraints(4);
  Eigen::Matrix4d inside = Eigen::Matrix4d::Identity();
  inside(2, 3) = 850;  // the camera moved past the face
  c.view_projection = c.view_projection * inside;
  ASSERT_TRUE(solver_->reset_to_rest().ok());
  auto r = solver_->solve_resident(rest_bones(*model_), c, SolveOptions());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("behind the camera"), std::string::npos) << r.error();
  auto after = solver_->read_params();
  ASSERT_TRUE(after.ok());
  const auto rest = rest_params(*model_);
  for (size_t k = 0; k < rest.size(); ++k) EXPECT_LT(((*after)[k].t - rest[k].t).norm(), 1e-4) << "patch " << k;
}

TEST_P(VulkanSolverTest, SolvesReachTheCpuEnergyAndFace) {
  for (const char* name : {"direct", "semantic", "anatomical"}) {
    auto sc = make_scenario(*model_, name);
    ASSERT_TRUE(sc.ok()) << sc.error();
    SolveOptions opt;
    GaussNewtonSolver cpu;
    auto p_cpu = rest_params(*model_), p_gpu = rest_params(*model_);
    auto r_cpu = cpu.solve(*model_, sc->bones, sc->constraints, &p_cpu, opt);
    ASSERT_TRUE(r_cpu.ok()) << r_cpu.error();
    auto r_gpu = solver_->solve(*model_, sc->bones, sc->constraints, &p_gpu, opt);
    ASSERT_TRUE(r_gpu.ok()) << r_gpu.error();
    // Both results in the CPU's double-precision energy.
    const AlmProblem problem(*model_, sc->bones, sc->constraints);
    const double e_cpu = problem.energy(p_cpu), e_gpu = problem.energy(p_gpu);
    EXPECT_LT(std::abs(e_gpu - e_cpu), 1e-3 * e_cpu) << name << ": cpu " << e_cpu << " vulkan " << e_gpu;
    EXPECT_LT(e_gpu, 0.99 * problem.energy(rest_params(*model_))) << name;  // it did move
    EXPECT_LT(rms(blend(*model_, p_gpu), blend(*model_, p_cpu)), 0.05) << name;
    auto face = solver_->read_face();
    ASSERT_TRUE(face.ok());
    EXPECT_LT(rms(*face, blend(*model_, p_gpu)), 1e-3) << name;  // the face buffer is the result
  }
}

TEST_P(VulkanSolverTest, RepeatedSolvesReplayAndMoveOnlyWhatChanged) {
  auto sc = make_scenario(*model_, "direct");
  ASSERT_TRUE(sc.ok());
  SolveOptions opt;
  ASSERT_TRUE(solver_->reset_to_rest().ok());
  auto first = solver_->solve_resident(sc->bones, sc->constraints, opt);
  ASSERT_TRUE(first.ok()) << first.error();
  const uint64_t buffers = hooks_->buffers_created(), pipelines = hooks_->pipelines_created();
  const int recordings = hooks_->recordings();
  EXPECT_EQ(recordings, 1);
  // The same constraints again, warm: only the 128 bytes of settings go up; the done flag
  // after each chunk and 32 bytes of results come back. The report is what the buffers
  // themselves counted (HostTraffic), so no byte moves that the figure leaves out.
  auto counted = [&](auto&& solve, HostTraffic* moved) {
    const HostTraffic before = context_->host_traffic();
    auto r = solve();
    const HostTraffic after = context_->host_traffic();
    *moved = {after.h2d_bytes - before.h2d_bytes, after.d2h_bytes - before.d2h_bytes};
    return r;
  };
  HostTraffic moved;
  auto again = counted([&] { return solver_->solve_resident(sc->bones, sc->constraints, opt); }, &moved);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->h2d_bytes, moved.h2d_bytes);
  EXPECT_EQ(again->d2h_bytes, moved.d2h_bytes);
  EXPECT_EQ(again->h2d_bytes, sizeof(gpu::SolveSettings));
  EXPECT_EQ(sizeof(gpu::SolveSettings), 128u);
  const int chunks = hooks_->last_run().done_reads;
  EXPECT_GE(chunks, 1);
  EXPECT_EQ(again->d2h_bytes, 32u + 4u * chunks);
  EXPECT_LE(again->final_energy, first->final_energy * (1 + 1e-5));
  // The dragged target moves: one 20-byte record more.
  ConstraintSet moved_set = sc->constraints;
  moved_set.positions[0].target += Vec3(0, 0, 1);
  auto drag = counted([&] { return solver_->solve_resident(sc->bones, moved_set, opt); }, &moved);
  ASSERT_TRUE(drag.ok());
  EXPECT_EQ(drag->h2d_bytes, 128u + 20u);
  EXPECT_EQ(drag->h2d_bytes, moved.h2d_bytes);
  EXPECT_EQ(drag->d2h_bytes, moved.d2h_bytes);
  EXPECT_EQ(drag->d2h_bytes, 32u + 4u * hooks_->last_run().done_reads);
  EXPECT_GT(drag->dispatches, 0);
  EXPECT_EQ(hooks_->buffers_created(), buffers);
  EXPECT_EQ(hooks_->pipelines_created(), pipelines);
  EXPECT_EQ(hooks_->recordings(), recordings);
  // The Solver interface's path reads the parameters back: counted too, the same way.
  auto params = rest_params(*model_);
  auto whole = counted([&] { return solver_->solve(*model_, sc->bones, sc->constraints, &params, opt); }, &moved);
  ASSERT_TRUE(whole.ok()) << whole.error();
  EXPECT_EQ(whole->h2d_bytes, moved.h2d_bytes);
  EXPECT_EQ(whole->d2h_bytes, moved.d2h_bytes);
  const uint64_t param_bytes = uint64_t(model_->patches.size()) * (12 + model_->modes) * 4;
  EXPECT_EQ(whole->d2h_bytes,
            32u + 4u * hooks_->last_run().done_reads + 4u + param_bytes);  // + the slot, the parameters
  EXPECT_GE(whole->h2d_bytes, 2 * param_bytes);                            // the rest parameters went up (both slots)
}

TEST_P(VulkanSolverTest, HonoursTheIterationCapAndBlendsWhatItHas) {
  auto sc = make_scenario(*model_, "semantic");
  ASSERT_TRUE(sc.ok());
  SolveOptions opt;
  opt.max_iterations = 2;
  ASSERT_TRUE(solver_->reset_to_rest().ok());
  auto r = solver_->solve_resident(sc->bones, sc->constraints, opt);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_LE(r->gn_iterations, 2);
  EXPECT_LT(r->final_energy, r->initial_energy);
  auto params = solver_->read_params();
  auto face = solver_->read_face();
  ASSERT_TRUE(params.ok() && face.ok());
  EXPECT_LT(rms(*face, blend(*model_, *params)), 1e-3);
}

// The Levenberg schedule is the host's (SolveOptions::levenberg), uploaded per solve: the
// device's final mu is the initial one divided by `decrease` per acceptance and multiplied by
// `increase` per rejection, and a heavily damped first step ends where the CPU's does.
TEST_P(VulkanSolverTest, FollowsTheUploadedLevenbergSchedule) {
  auto sc = make_scenario(*model_, "semantic");
  ASSERT_TRUE(sc.ok());
  SolveOptions opt;
  opt.max_iterations = 4;
  opt.levenberg = {/*initial_mu=*/0.5, /*decrease=*/2, /*increase=*/5, /*min_mu=*/1e-3, /*max_rejections=*/10};
  ASSERT_TRUE(solver_->reset_to_rest().ok());
  auto r = solver_->solve_resident(sc->bones, sc->constraints, opt);
  ASSERT_TRUE(r.ok()) << r.error();
  const gpu::State g = hooks_->state();
  ASSERT_GT(g.accepted, 0u);
  double mu = opt.levenberg.initial_mu;  // rejections only follow the last acceptance here
  for (uint32_t i = 0; i < g.accepted; ++i) mu = std::max(mu / opt.levenberg.decrease, opt.levenberg.min_mu);
  for (uint32_t i = g.accepted; i < g.steps; ++i) mu *= opt.levenberg.increase;
  EXPECT_NEAR(g.mu, mu, 1e-5 * mu) << g.accepted << " accepted of " << g.steps;

  // One step with mu = 30: much shorter than the default's, on both backends alike.
  SolveOptions one;
  one.max_iterations = 1;
  SolveOptions damped = one;
  damped.levenberg.initial_mu = 30;
  const AlmProblem problem(*model_, sc->bones, sc->constraints);
  auto energy_after = [&](Solver* s, const SolveOptions& o) {
    auto p = rest_params(*model_);
    auto rep = s->solve(*model_, sc->bones, sc->constraints, &p, o);
    EXPECT_TRUE(rep.ok()) << rep.error();
    return problem.energy(p);
  };
  GaussNewtonSolver cpu;
  const double e_cpu = energy_after(&cpu, damped), e_gpu = energy_after(solver_.get(), damped);
  const double e_default = energy_after(&cpu, one), e0 = problem.energy(rest_params(*model_));
  EXPECT_GT(e_cpu - e_default, 0.05 * (e0 - e_default)) << "the damping made no difference";
  EXPECT_LT(std::abs(e_gpu - e_cpu), 1e-3 * (e0 - e_cpu)) << "cpu " << e_cpu << " vulkan " << e_gpu;

  SolveOptions bad;
  bad.levenberg.increase = 1;  // could cycle without ever shortening a step
  EXPECT_FALSE(solver_->solve_resident(sc->bones, sc->constraints, bad).ok());
}

TEST_P(VulkanSolverTest, RejectsBadInputWithoutTouchingTheDevice) {
  auto sc = make_scenario(*model_, "direct");
  ASSERT_TRUE(sc.ok());
  ASSERT_TRUE(solver_->reset_to_rest().ok());
  auto rest = solver_->read_params();
  ASSERT_TRUE(rest.ok());
  const HostTraffic before = context_->host_traffic();
  ConstraintSet bad = sc->constraints;
  bad.positions[3].target.x() = std::nan("");
  auto params = rest_params(*model_);
  params[0].t.x() += 1;  // would be uploaded by a solve that got that far
  auto r = solver_->solve(*model_, sc->bones, bad, &params, SolveOptions());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("position target 3"), std::string::npos) << r.error();
  bad = sc->constraints;
  bad.positions[0].vertex = 1 << 30;
  EXPECT_FALSE(solver_->solve_resident(sc->bones, bad, SolveOptions()).ok());
  params.pop_back();
  EXPECT_FALSE(solver_->set_params(params).ok());
  Model other = *model_;
  other.patches.pop_back();
  params = rest_params(other);
  EXPECT_FALSE(solver_->solve(other, sc->bones, sc->constraints, &params, SolveOptions()).ok());
  // Not a byte written to the device, and its parameters as they were.
  EXPECT_EQ(context_->host_traffic().h2d_bytes, before.h2d_bytes);
  auto after = solver_->read_params();
  ASSERT_TRUE(after.ok());
  for (size_t k = 0; k < rest->size(); ++k) {
    EXPECT_EQ((*after)[k].t, (*rest)[k].t) << "patch " << k;
    EXPECT_EQ((*after)[k].alpha, (*rest)[k].alpha) << "patch " << k;
  }
}

// The non-blocking solve: submit returns at once, poll reports the same solve as the blocking
// call, and nothing else touches the solver while it is in flight.
TEST_P(VulkanSolverTest, SubmitAndPollGiveTheBlockingSolve) {
  auto sc = make_scenario(*model_, "direct");
  ASSERT_TRUE(sc.ok());
  SolveOptions opt;
  ASSERT_TRUE(solver_->reset_to_rest().ok());
  auto blocking = solver_->solve_resident(sc->bones, sc->constraints, opt);
  ASSERT_TRUE(blocking.ok()) << blocking.error();
  ASSERT_TRUE(solver_->reset_to_rest().ok());
  ASSERT_TRUE(solver_->submit(sc->bones, sc->constraints, opt).ok());
  EXPECT_TRUE(solver_->in_flight());
  const auto busy = solver_->read_face();
  ASSERT_FALSE(busy.ok());
  EXPECT_NE(busy.error().find("in flight"), std::string::npos) << busy.error();
  EXPECT_FALSE(solver_->submit(sc->bones, sc->constraints, opt).ok());
  std::optional<SolveReport> rep;
  while (!rep) {
    auto p = solver_->poll();
    ASSERT_TRUE(p.ok()) << p.error();
    rep = *p;
  }
  EXPECT_FALSE(solver_->in_flight());
  EXPECT_EQ(rep->gn_iterations, blocking->gn_iterations);
  EXPECT_EQ(rep->final_energy, blocking->final_energy);  // the same commands on the same data
  EXPECT_TRUE(solver_->read_face().ok());
}

// The sculpting core on the Vulkan backend: edits across a bake (which re-uploads the patch
// means) land where the CPU reference puts them.
TEST_P(VulkanSolverTest, EditorEditsAcrossABakeMatchTheCpuBackend) {
  ops::Drag drag;
  drag.point.landmark = "nose_tip";
  drag.by = Vec3(0, 2, 5);
  const auto both =
      on_both({drag, ops::Bake{}, ops::Semantic{"age", 12, std::nullopt}, ops::BoneMove{Vec3(0, 0, 3), Vec3::Zero()}});
  ASSERT_TRUE(both->device);
  const Editor &on_cpu = *both->on_cpu, &on_gpu = *both->on_gpu;
  EXPECT_LT(rms(on_gpu.face(), on_cpu.face()), 0.05);
  double moved = 0;
  for (size_t i = 0; i < model_->mean_face.size(); ++i)
    moved = std::max(moved, (on_gpu.face()[i] - model_->mean_face[i]).norm());
  EXPECT_GT(moved, 2.0);
}

// Near the minimum a float energy moves by its rounding from one parameter set to the next
// (on the default model up to 1.5e-5 of E, more than the device's relative tolerance), so a
// trial could look like a rise, be rejected, and the damping climb for tens of iterations of
// noise. The device stops on the model's own price of the step instead: from the CPU
// reference's minimum it stops at once, at the CPU's energy. The face stands 1.7 m from the
// origin (a standing character's head in a game's world), which makes the rounding of the
// predictions, and so of E, larger: there the old rule took 20 iterations on the drag.
TEST_P(VulkanSolverTest, FloatRoundingOfTheEnergyDoesNotKeepTheSolveGoing) {
  for (const char* name : {"direct", "semantic", "anatomical"}) {
    auto sc = make_scenario(*model_, name);
    ASSERT_TRUE(sc.ok()) << sc.error();
    const Vec3 away(0, 1700, 0);
    for (auto& t : sc->constraints.positions) t.target += away;
    for (auto* b : {&sc->bones.skull, &sc->bones.jaw})
      for (Vec3& v : *b) v += away;
    SolveOptions tight;
    tight.relative_tolerance = 1e-12;
    GaussNewtonSolver cpu;
    auto p = rest_params(*model_);
    for (auto& q : p) q.t += away;
    ASSERT_TRUE(cpu.solve(*model_, sc->bones, sc->constraints, &p, tight).ok());
    const AlmProblem problem(*model_, sc->bones, sc->constraints);
    const double e_min = problem.energy(p);
    auto r = solver_->solve(*model_, sc->bones, sc->constraints, &p, SolveOptions{});
    ASSERT_TRUE(r.ok()) << r.error();
    std::printf("%s from the minimum: %d GN, %d CG; energy %.9g -> %.9g\n", name, r->gn_iterations, r->pcg_iterations,
                e_min, problem.energy(p));
    EXPECT_LE(r->gn_iterations, 2) << name;
    EXPECT_LT(problem.energy(p) - e_min, 1e-5 * e_min) << name;
  }
}

// With the bones as unknowns, at coefficients away from the c0 the bones are posed at and with
// a third of the samples released: the device's energy (the samples' bone offsets, the prior,
// the released anchors) and border are the CPU reference's, and so are its PCG iterates after
// one and ten CG iterations (the border in the product, the bones' corner and gradient, the
// Schur complement in the preconditioner), the bones' rows included.
TEST_P(VulkanSolverTest, TheBonesBorderEnergyAndPcgMatchTheCpuReference) {
  const Model& m = *model_;
  const auto params = jittered(11);
  ConstraintSet c = testing::released_constraints(m, 12);
  const BoneState bones = testing::with_bone_unknowns(m, &c);
  const int C = c.bones.count(), KN = int(m.patches.size()) * (6 + m.modes);
  ASSERT_GT(C, 2);
  const Eigen::VectorXd at = testing::off_c0(c.bones);
  const OverlapTopology topo = overlap_topology(m);
  AlmWorkspace w;
  AlmAssembly problem(m, bones, c, topo, &w, 1);
  problem.anchor_released(params);
  problem.set_bone_coefficients(at);
  BlockSparseMatrix H = normal_equations_structure(m, 6 + m.modes);
  Eigen::VectorXd g;
  problem.normal_equations(params, &H, &g);

  ASSERT_TRUE(solver_->set_params(params).ok());
  auto e = hooks_->energy(bones, c, &at);
  ASSERT_TRUE(e.ok()) << e.error();
  const double cpu = problem.energy(params);
  EXPECT_NEAR(*e, cpu, 1e-4 * cpu);
  auto gpu = hooks_->assemble(bones, c, &at);
  ASSERT_TRUE(gpu.ok()) << gpu.error();
  ASSERT_EQ(gpu->border.rows(), KN);
  ASSERT_EQ(gpu->border.cols(), C);
  const double bmax = H.border.cwiseAbs().maxCoeff(), berr = (gpu->border - H.border).cwiseAbs().maxCoeff();
  std::printf("border: largest %.3g, largest difference %.3g\n", bmax, berr);
  EXPECT_GT(bmax, 0);
  EXPECT_LT(berr, 1e-4 * bmax);
  EXPECT_LT((gpu->g - g.head(KN)).cwiseAbs().maxCoeff(), 1e-4 * g.cwiseAbs().maxCoeff());
  for (int iterations : {1, 10}) {
    Eigen::VectorXd x;
    pcg(H, 1e-4, -g, &x, iterations, 0);
    auto y = hooks_->pcg(1e-4, iterations);
    ASSERT_TRUE(y.ok()) << y.error();
    ASSERT_EQ(y->size(), KN + C);
    const double err = (*y - x).cwiseAbs().maxCoeff(), bone_err = (y->tail(C) - x.tail(C)).cwiseAbs().maxCoeff();
    std::printf("%d CG iterations: largest difference %.3g (bones %.3g) of %.3g (bones %.3g)\n", iterations, err,
                bone_err, x.cwiseAbs().maxCoeff(), x.tail(C).cwiseAbs().maxCoeff());
    EXPECT_LT(err, 2e-3 * x.cwiseAbs().maxCoeff()) << iterations << " iterations";
    EXPECT_LT(bone_err, 2e-3 * x.tail(C).cwiseAbs().maxCoeff()) << iterations << " iterations";
  }
}

// The skin and the bones in one solve on the device (docs/design.md#bone-inference): from the
// skin over a jaw moved 5 mm forward (the anatomical scenario's solve), the mean bones, half of
// the samples released to 0.3, the bones' coefficients as unknowns. The device starts at the CPU's energy (the prior
// and the released samples' anchors included) and ends at it (both results in the CPU's double energy at their own
// coefficients), at the same coefficients and face, and its preconditioner keeps the border (CG iterations per
// Gauss-Newton step as few as the CPU's, within 2x).
TEST_P(VulkanSolverTest, TheJointSolveOfSkinAndBonesMatchesTheCpuReference) {
  const Model& m = *model_;
  auto sc = make_scenario(m, "anatomical");
  ASSERT_TRUE(sc.ok()) << sc.error();
  const Eigen::VectorXd skull = Eigen::VectorXd::Zero(m.skull.variance.size()),
                        jaw = Eigen::VectorXd::Zero(m.jaw.variance.size());
  const BoneState bones = posed_bones(m, rest_pose(m), skull, jaw);
  ConstraintSet c = sc->constraints;
  GaussNewtonSolver cpu;
  auto start = rest_params(m);
  ASSERT_TRUE(cpu.solve(m, sc->bones, c, &start, {}).ok());
  c.anatomy_scale.assign(m.samples.size(), 1.0);
  for (size_t j = 0; j < m.samples.size(); j += 2) c.anatomy_scale[j] = 0.3;
  BoneFitOptions fo;
  fo.anatomy = c.weights.anatomy;
  c.bones = bone_unknowns(m, rest_pose(m), skull, jaw, fo);
  auto p_cpu = start, p_gpu = start;
  auto r_cpu = cpu.solve(m, bones, c, &p_cpu, {});
  ASSERT_TRUE(r_cpu.ok()) << r_cpu.error();
  auto r_gpu = solver_->solve(m, bones, c, &p_gpu, {});
  ASSERT_TRUE(r_gpu.ok()) << r_gpu.error();
  ASSERT_EQ(r_gpu->bone_coefficients.size(), c.bones.count());
  EXPECT_EQ(r_gpu->unknowns, r_cpu->unknowns);
  EXPECT_NEAR(r_gpu->initial_energy, r_cpu->initial_energy, 1e-4 * r_cpu->initial_energy);
  auto energy_at = [&](const std::vector<PatchParams>& p, const Eigen::VectorXd& coefficients) {
    AlmProblem problem(m, bones, c);
    problem.anchor_released(start);
    problem.set_bone_coefficients(coefficients);
    return problem.energy(p);
  };
  const double e_cpu = energy_at(p_cpu, r_cpu->bone_coefficients), e_gpu = energy_at(p_gpu, r_gpu->bone_coefficients);
  const double moved = r_cpu->bone_coefficients.norm(),
               apart = (r_gpu->bone_coefficients - r_cpu->bone_coefficients).norm();
  std::printf("energy %.6g -> cpu %.6g, vulkan %.6g; |c| %.3f, %.2e apart; CG per GN step cpu %.1f, vulkan %.1f\n",
              energy_at(start, c.bones.c0), e_cpu, e_gpu, moved, apart,
              double(r_cpu->pcg_iterations) / r_cpu->gn_iterations,
              double(r_gpu->pcg_iterations) / r_gpu->gn_iterations);
  // Both report where their last PCG call stopped: converged to their tolerance (the device's
  // floored at 1e-5 in float32) or at the cap.
  std::printf("last PCG call's relative residual: cpu %.3g, vulkan %.3g\n", r_cpu->pcg_residual, r_gpu->pcg_residual);
  EXPECT_GT(r_gpu->pcg_residual, 0);
  EXPECT_LE(r_gpu->pcg_residual, 1e-5);
  EXPECT_GT(r_cpu->pcg_residual, 0);
  EXPECT_LE(r_cpu->pcg_residual, 1e-5);
  EXPECT_LT(std::abs(e_gpu - e_cpu), 1e-3 * e_cpu);
  EXPECT_LT(e_gpu, 0.99 * energy_at(start, c.bones.c0));  // it did move
  EXPECT_GT(moved, 0.1);                                  // and the bones with it
  EXPECT_LT(apart, 0.05 * moved);
  EXPECT_LT(rms(blend(m, p_gpu), blend(m, p_cpu)), 0.05);

  // Each kind of solve replays its own command buffers: a step of 12 dispatches with the bones'
  // kernels (and the joint PCG's resuming ones on a CPU device: 2 more at 200 iterations), of 8
  // without them (none of their dispatches, not even empty ones), and a solve
  // without bone unknowns after a joint one, from the rest parameters, still reaches the CPU's
  // energy (at `start`, the CPU's solve of the same constraints from the same place).
  auto recorded = [](const CommandProgram::Run& run, int per_step) {
    int n = 0;
    for (int chunk : run.chunks)
      n += chunk == 0   ? CommandProgram::kPreamble + CommandProgram::kFirstSteps * per_step + 2
           : chunk == 1 ? CommandProgram::kMoreSteps * per_step + 2
                        : 2;
    return n;
  };
  const CommandProgram::Run joint = hooks_->last_run();
  EXPECT_TRUE(joint.bones);
  const uint32_t slice = hooks_->pcg_slice(true);  // 0: a call in one dispatch
  EXPECT_EQ(hooks_->step_dispatches(true), 12 + (slice == 0 || slice >= 200 ? 0 : int((200 + slice - 1) / slice) - 1));
  EXPECT_EQ(joint.dispatches_recorded, recorded(joint, hooks_->step_dispatches(true)));
  auto p_plain = rest_params(m);
  auto r_plain = solver_->solve(m, sc->bones, sc->constraints, &p_plain, {});
  ASSERT_TRUE(r_plain.ok()) << r_plain.error();
  const CommandProgram::Run plain = hooks_->last_run();
  EXPECT_FALSE(plain.bones);
  EXPECT_EQ(plain.dispatches_recorded, recorded(plain, 8));
  const AlmProblem plain_problem(m, sc->bones, sc->constraints);
  EXPECT_LT(std::abs(plain_problem.energy(p_plain) - plain_problem.energy(start)), 1e-3 * plain_problem.energy(start));
}

// Bones that follow the skin are the same on both backends: the drag's own solve and the joint
// solve of skin and bones after it run on each (docs/design.md#bone-inference), so a chin drag
// ends with the same inferred coefficients and face to float precision.
// Where the device's face and the CPU reference's part after an age slider that follows a
// drag: at the crown, far from every constraint, whose skin is held only by the overlap and
// the anatomy (a weakly determined direction). The device stops earlier (its relative and PCG
// tolerances are floored at float32's 1e-5, the CPU's are 1e-6 and 1e-8): the CPU reference
// stopped by the device's rules lands where the device does, not where the CPU does, at an
// energy as close: the difference is the stop, not the device's arithmetic.
TEST_P(VulkanSolverTest, TheCrownPartsByTheStoppingRuleNotByTheDevice) {
  Editor editor(*model_, 3);
  GaussNewtonSolver cpu;
  editor.set_solver(&cpu);
  const int nose = model_->landmarks.at("nose_tip");
  ASSERT_TRUE(editor
                  .apply(ops::Drag{PointRef{nose, std::nullopt, std::nullopt}, model_->mean_face[nose] + Vec3(0, 0, 6),
                                   std::nullopt, 15, 40})
                  .ok());
  const std::vector<PatchParams> start = editor.params();
  ASSERT_TRUE(editor.apply(ops::Semantic{"age", 12, std::nullopt}).ok());
  const ConstraintSet c = editor.constraints();
  const BoneState bones = editor.bones();
  SolveOptions tight, loose;
  loose.relative_tolerance = 1e-5;  // the device's floors (solve_inputs.cc)
  loose.pcg_tolerance = 1e-5;
  auto p_tight = start, p_loose = start, p_gpu = start;
  auto r_tight = cpu.solve(*model_, bones, c, &p_tight, tight);
  auto r_loose = cpu.solve(*model_, bones, c, &p_loose, loose);
  auto r_gpu = solver_->solve(*model_, bones, c, &p_gpu, tight);
  ASSERT_TRUE(r_tight.ok() && r_loose.ok() && r_gpu.ok());
  const auto X_tight = blend(*model_, p_tight), X_loose = blend(*model_, p_loose), X_gpu = blend(*model_, p_gpu);
  // The crown: the top tenth of the face by height.
  std::vector<double> ys;
  for (const Vec3& x : model_->mean_face) ys.push_back(x.y());
  std::nth_element(ys.begin(), ys.begin() + ys.size() * 9 / 10, ys.end());
  const double top = ys[ys.size() * 9 / 10];
  double tight_gpu = 0, loose_gpu = 0, tight_loose = 0;
  for (size_t v = 0; v < X_tight.size(); ++v) {
    if (model_->mean_face[v].y() < top) continue;
    tight_gpu = std::max(tight_gpu, (X_tight[v] - X_gpu[v]).norm());
    loose_gpu = std::max(loose_gpu, (X_loose[v] - X_gpu[v]).norm());
    tight_loose = std::max(tight_loose, (X_tight[v] - X_loose[v]).norm());
  }
  const AlmProblem problem(*model_, bones, c);
  const double e_tight = problem.energy(p_tight), e_loose = problem.energy(p_loose), e_gpu = problem.energy(p_gpu);
  std::printf(
      "crown, largest vertex difference: cpu - device %.3f mm, cpu stopped as the device - device %.3f mm, "
      "cpu - cpu stopped as the device %.3f mm; energies (double) cpu %.7g, as the device %.7g, device %.7g; "
      "GN iterations %d, %d, %d\n",
      tight_gpu, loose_gpu, tight_loose, e_tight, e_loose, e_gpu, r_tight->gn_iterations, r_loose->gn_iterations,
      r_gpu->gn_iterations);
  // On the fold-free corpus the crown is better determined: the backends part by 0.08 mm there
  // (1.03 mm on the folded one, where the device landed where the device's rules stop). Either
  // they agree within 0.1 mm, or the device lands where its stopping rules do.
  EXPECT_TRUE(tight_gpu < 0.1 || loose_gpu < 0.25 * tight_gpu + 1e-3) << tight_gpu << " " << loose_gpu;
  EXPECT_LT(std::abs(e_gpu - e_loose), 1e-4 * e_tight);
  EXPECT_LT(std::abs(e_gpu - e_tight), 1e-4 * e_tight);
}

// A symmetric 2D drag (the mirror handle's target a mirrored projection: kMirrorBit) gives
// the CPU reference's face on the device.
TEST_P(VulkanSolverTest, ASymmetricTwoDDragMatchesTheCpuBackend) {
  View view;
  view.eye = Vec3(150, 40, 650);
  view.target = model_->mean_face[model_->landmarks.at("nose_tip")];
  ops::Drag2d d;
  d.point.vertex = model_->landmarks.at("mouth_corner_l");
  d.view = view;
  d.to_px = project_to_pixels(view, model_->mean_face[*d.point.vertex]) + Eigen::Vector2d(8, -5);
  const auto both = on_both({ops::Symmetry{true}, d});
  ASSERT_TRUE(both->device);
  const int a = *d.point.vertex, m = model_->mirror[a];
  const auto &cpu = both->on_cpu->face(), &gpu = both->on_gpu->face();
  std::printf("mirror handle moved %.2f mm on the cpu, %.2f on the device; faces %.2e mm rms apart\n",
              (cpu[m] - model_->mean_face[m]).norm(), (gpu[m] - model_->mean_face[m]).norm(), rms(cpu, gpu));
  EXPECT_GT((gpu[m] - model_->mean_face[m]).norm(), 1.0);
  EXPECT_LT(rms(cpu, gpu), 0.01);
}

TEST_P(VulkanSolverTest, BonesFollowingTheSkinMatchTheCpuBackend) {
  ops::Drag drag;
  drag.point.landmark = "pogonion";
  drag.by = Vec3(0, 0, 6);
  const auto both = on_both({ops::BonesFollow{true}, drag});
  ASSERT_TRUE(both->device);
  const Editor &on_cpu = *both->on_cpu, &on_gpu = *both->on_gpu;
  double coefficients = 0, apart = 0;
  for (int k = 0; k < int(model_->jaw.variance.size()); ++k) {
    coefficients += std::abs(on_cpu.bone_coefficient(1, k));
    apart += std::abs(on_gpu.bone_coefficient(1, k) - on_cpu.bone_coefficient(1, k));
  }
  std::printf("jaw coefficients |c|_1 %.3f on the CPU, %.2e apart on the device\n", coefficients, apart);
  EXPECT_GT(coefficients, 0.2);  // the jaw did follow
  EXPECT_LT(apart, 0.05 * coefficients);
  EXPECT_LT(rms(on_gpu.bones().jaw, on_cpu.bones().jaw), 0.05);
  EXPECT_LT(rms(on_gpu.face(), on_cpu.face()), 0.05);
}

// A device lost mid-session (mid-gesture too) costs no op: the op that met it runs again on
// the editor's CPU reference from the state before it, every later one runs there, and the
// face ends where an editor on the CPU throughout ends. The loss is a host's answer
// (Interposer): the Nth vkQueueSubmit, vkWaitForFences or vkGetFenceStatus returns
// VK_ERROR_DEVICE_LOST, and every later one too.
TEST_P(VulkanSolverTest, ALostDeviceCostsNoOp) {
  using Host = testing::Interposer<1>;
  const int nose = model_->landmarks.at("nose_tip");
  ops::Drag drag{PointRef{nose, std::nullopt, std::nullopt}, model_->mean_face[nose] + Vec3(0, 0, 6), std::nullopt, 15,
                 40};
  ops::Drag further = drag;
  further.to = model_->mean_face[nose] + Vec3(0, 2, 9);
  const ops::Semantic age{"age", 10, std::nullopt};
  for (testing::LostAt at : {testing::LostAt::kSubmit, testing::LostAt::kWait, testing::LostAt::kStatus}) {
    SCOPED_TRACE("lost at " + std::to_string(int(at)));
    Host::reset();
    auto host = through_host<1>();
    ASSERT_TRUE(host);
    Editor on_cpu(*model_, 3), on_gpu(*model_, 3);
    GaussNewtonSolver cpu;
    on_cpu.set_solver(&cpu);
    auto vs = VulkanSolver::create(host.get(), on_gpu.model(), VulkanSolverOptions{false, GetParam()});
    ASSERT_TRUE(vs.ok()) << vs.error();
    on_gpu.set_solver(vs->get());
    auto both = [&](const EditOp& op, Gesture g) {
      auto a = on_cpu.apply(op, g), b = on_gpu.apply(op, g);
      ASSERT_TRUE(a.ok()) << a.error();
      ASSERT_TRUE(b.ok()) << b.error();
    };
    both(age, Gesture::kWhole);
    both(drag, Gesture::kBegin);
    both(drag, Gesture::kMove);
    EXPECT_EQ(on_gpu.solver(), vs->get());
    EXPECT_GT(Host::state().submits, 0);   // the solves went through the host's functions
    Host::arm(at, 1);                      // mid-gesture: the device holds the frames' parameters
    if (at == testing::LostAt::kStatus) {  // a frame loop's move, polled without waiting
      ASSERT_TRUE(on_gpu.submit(further).ok());
      std::optional<OpReport> move;
      while (!move) {
        auto polled = on_gpu.poll(false);
        ASSERT_TRUE(polled.ok()) << polled.error();
        move = *polled;
      }
      EXPECT_TRUE(move->solved);
      ASSERT_TRUE(on_cpu.apply(further, Gesture::kMove).ok());
    } else {
      both(further, Gesture::kMove);
    }
    EXPECT_TRUE(Host::state().lost);
    EXPECT_STREQ(on_gpu.solver()->name(), "cpu");
    EXPECT_NE(on_gpu.backend_note().find("VK_ERROR_DEVICE_LOST"), std::string::npos) << on_gpu.backend_note();
    both(further, Gesture::kEnd);
    both(ops::Bake{}, Gesture::kWhole);
    both(ops::Undo{}, Gesture::kWhole);
    EXPECT_EQ(on_gpu.log().size(), on_cpu.log().size());
    EXPECT_LT(rms(on_gpu.face(), on_cpu.face()), 0.05);
    EXPECT_GT((on_gpu.face()[nose] - model_->mean_face[nose]).norm(), 5.0);  // the drag is there
  }
}

// Two hosts in one process, each with its own vkGetInstanceProcAddr (the second's memory
// discrete: device-local memory the host cannot map): each editor calls its own host's
// functions only, both edit, and the two faces are the same bit for bit.
TEST_P(VulkanSolverTest, TwoHostsInOneProcessEachKeepTheirOwnFunctions) {
  using First = testing::Interposer<1>;
  using Second = testing::Interposer<2>;
  First::reset();
  Second::reset();
  Second::state().discrete = true;
  auto first = through_host<1>(), second = through_host<2>();
  ASSERT_TRUE(first && second);
  Editor a(*model_, 3), b(*model_, 3);
  auto sa = VulkanSolver::create(first.get(), a.model(), VulkanSolverOptions{false, GetParam()});
  auto sb = VulkanSolver::create(second.get(), b.model(), VulkanSolverOptions{false, GetParam()});
  ASSERT_TRUE(sa.ok() && sb.ok()) << (sa ? sb.error() : sa.error());
  a.set_solver(sa->get());
  b.set_solver(sb->get());
  const int nose = model_->landmarks.at("nose_tip");
  const ops::Drag drag{PointRef{nose, std::nullopt, std::nullopt}, model_->mean_face[nose] + Vec3(0, 1, 6),
                       std::nullopt, 15, 40};
  for (const EditOp& op : std::vector<EditOp>{ops::Semantic{"age", 8, std::nullopt}, drag}) {
    const int first_submits = First::state().submits, second_submits = Second::state().submits;
    ASSERT_TRUE(a.apply(op).ok());
    EXPECT_GT(First::state().submits, first_submits);
    EXPECT_EQ(Second::state().submits, second_submits);  // a's solve called a's host only
    const int after_a = First::state().submits;
    ASSERT_TRUE(b.apply(op).ok());
    EXPECT_EQ(First::state().submits, after_a);
    EXPECT_GT(Second::state().submits, second_submits);
  }
  EXPECT_STREQ(a.solver()->name(), b.solver()->name());
  EXPECT_EQ(a.face(), b.face());
  EXPECT_GT((a.face()[nose] - model_->mean_face[nose]).norm(), 4.0);
  auto fa = (*sa)->read_face(), fb = (*sb)->read_face();
  ASSERT_TRUE(fa.ok() && fb.ok());
  EXPECT_EQ(*fa, *fb);
}

// The studio's path on the Vulkan backend: a gesture's frames keep the parameters on the
// device (each frame moves the changed constraint and the settings up, the done flags and the
// results down, as the buffers themselves counted), the editor's host parameters stay where
// the gesture began, and its end is the face the whole op gives.
TEST_P(VulkanSolverTest, GestureFramesStayOnTheDevice) {
  Editor gesture(*model_, 3), whole(*model_, 3);
  auto on_gesture = VulkanSolver::create(context_.get(), gesture.model(), VulkanSolverOptions{false, GetParam()});
  auto on_whole = VulkanSolver::create(context_.get(), whole.model(), VulkanSolverOptions{false, GetParam()});
  ASSERT_TRUE(on_gesture.ok() && on_whole.ok());
  gesture.set_solver(on_gesture->get());
  whole.set_solver(on_whole->get());
  const ByteCounter bytes = [&] {
    const HostTraffic t = context_->host_traffic();
    return std::pair<uint64_t, uint64_t>(t.h2d_bytes, t.d2h_bytes);
  };
  const std::vector<PatchParams> rest = gesture.params();
  const int nose = model_->landmarks.at("nose_tip");
  // Mid-gesture: the device's face moves, the editor's parameters do not.
  ops::Drag drag{PointRef{nose, std::nullopt, std::nullopt}, model_->mean_face[nose] + Vec3(0, 0, 10), std::nullopt, 15,
                 40};
  ASSERT_TRUE(gesture.apply(drag, Gesture::kBegin).ok());
  ASSERT_TRUE(gesture.apply(drag, Gesture::kMove).ok());
  auto live = (*on_gesture)->read_face();
  ASSERT_TRUE(live.ok());
  EXPECT_GT(((*live)[nose] - model_->mean_face[nose]).norm(), 3.0);
  EXPECT_EQ(gesture.params()[0].t, rest[0].t);
  EXPECT_LT((gesture.face()[nose] - model_->mean_face[nose]).norm(), 1e-6);
  ASSERT_TRUE(gesture.apply(ops::Undo{}).ok());  // cancels it; the device shows the mean face again
  live = (*on_gesture)->read_face();
  ASSERT_TRUE(live.ok());
  EXPECT_LT(((*live)[nose] - model_->mean_face[nose]).norm(), 1e-3);
  auto run = run_gesture(&gesture, "drag", 8, bytes);
  ASSERT_TRUE(run.ok()) << run.error();
  for (size_t i = 1; i < run->frames.size(); ++i) {
    const GestureFrame& f = run->frames[i];
    EXPECT_EQ(f.h2d_bytes, sizeof(gpu::SolveSettings) + sizeof(gpu::Constraint)) << "frame " << i;
    EXPECT_LE(f.d2h_bytes, 64u) << "frame " << i;
    EXPECT_EQ((f.d2h_bytes - 32) % 4, 0u) << "frame " << i << ": 32 bytes of results and 4-byte done flags";
  }
  // The release: the begin's parameters up once, the result down once.
  const uint64_t params_bytes = uint64_t(model_->patches.size()) * (12 + model_->modes) * 4;
  EXPECT_GE(run->end.h2d_bytes, 2 * params_bytes);
  EXPECT_LE(run->end.d2h_bytes, params_bytes + 256);
  ASSERT_TRUE(whole.apply(drag).ok());
  double worst = 0;
  for (size_t v = 0; v < model_->mean_face.size(); ++v)
    worst = std::max(worst, (gesture.face()[v] - whole.face()[v]).norm());
  EXPECT_LT(worst, 1e-5) << "the gesture's end is the logged op, replayed";
  EXPECT_GT((gesture.face()[nose] - model_->mean_face[nose]).norm(), 5.0);
  EXPECT_NE(gesture.params()[0].t, rest[0].t);  // and the host has the result now
}

// A host's frame loop: a gesture's move submitted and polled gives the device the face the
// blocking move gives; while it is in flight the editor refuses everything else.
TEST_P(VulkanSolverTest, EditorMovesCanBeSubmittedAndPolled) {
  Editor polled(*model_, 3), blocking(*model_, 3);
  auto on_polled = VulkanSolver::create(context_.get(), polled.model(), VulkanSolverOptions{false, GetParam()});
  auto on_blocking = VulkanSolver::create(context_.get(), blocking.model(), VulkanSolverOptions{false, GetParam()});
  ASSERT_TRUE(on_polled.ok() && on_blocking.ok());
  polled.set_solver(on_polled->get());
  blocking.set_solver(on_blocking->get());
  const int nose = model_->landmarks.at("nose_tip");
  auto drag = [&](double mm) {
    return ops::Drag{PointRef{nose, std::nullopt, std::nullopt}, model_->mean_face[nose] + Vec3(0, 0, mm), std::nullopt,
                     15, 40};
  };
  EXPECT_FALSE(polled.submit(drag(8)).ok()) << "no gesture under way";
  for (Editor* e : {&polled, &blocking}) ASSERT_TRUE(e->apply(drag(4), Gesture::kBegin).ok());
  ASSERT_TRUE(blocking.apply(drag(8), Gesture::kMove).ok());
  ASSERT_TRUE(polled.submit(drag(8)).ok());
  EXPECT_TRUE(polled.in_flight());
  const auto refused = polled.apply(ops::Undo{});
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("in flight"), std::string::npos) << refused.error();
  EXPECT_FALSE(polled.submit(drag(9)).ok());
  std::optional<OpReport> rep;
  while (!rep) {
    auto p = polled.poll();
    ASSERT_TRUE(p.ok()) << p.error();
    rep = *p;
  }
  EXPECT_TRUE(rep->solved);
  EXPECT_FALSE(polled.in_flight());
  auto a = (*on_polled)->read_face(), b = (*on_blocking)->read_face();
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_GT(((*a)[nose] - model_->mean_face[nose]).norm(), 4.0);
  for (size_t v = 0; v < a->size(); ++v) ASSERT_LT(((*a)[v] - (*b)[v]).norm(), 1e-5) << "vertex " << v;
  for (Editor* e : {&polled, &blocking}) ASSERT_TRUE(e->apply(drag(8), Gesture::kEnd).ok());
  EXPECT_EQ(polled.log().size(), 1u);
  // The CPU reference keeps nothing: its moves are applied, not submitted.
  GaussNewtonSolver cpu;
  Editor on_cpu(*model_, 3);
  on_cpu.set_solver(&cpu);
  ASSERT_TRUE(on_cpu.apply(drag(4), Gesture::kBegin).ok());
  const auto no = on_cpu.submit(drag(8));
  ASSERT_FALSE(no.ok());
  EXPECT_NE(no.error().find("keeps the parameters"), std::string::npos) << no.error();
}

INSTANTIATE_TEST_SUITE_P(Lanes, VulkanSolverTest, ::testing::Values(0, 64), [](const auto& info) {
  return info.param == 0 ? std::string("Device") : std::string("Gpu64");
});

TEST(VulkanContextTest, AdoptRefusesMissingHandlesAndPicksDevicesByName) {
  EXPECT_FALSE(VulkanContext::adopt({}).ok());
  ContextOptions co;
  co.device = "no such device";
  auto c = VulkanContext::create(co);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("no suitable device matching 'no such device'"), std::string::npos) << c.error();
  co.device = "0";
  auto first = VulkanContext::create(co);
  ASSERT_TRUE(first.ok()) << first.error();
  EXPECT_FALSE((*first)->device_name().empty());
}

// Lanes the device cannot run are refused at creation, naming its limit; the device's own
// choice and any width up to the limit are taken (the kernels assume no subgroup size).
TEST(VulkanContextTest, LanesBeyondTheDevicesWorkgroupLimitAreRefused) {
  auto m = testing::fixture_model();
  ASSERT_TRUE(m.ok()) << m.error();
  ContextOptions co;
  co.validation = validation_wanted();
  auto c = VulkanContext::create(co);
  ASSERT_TRUE(c.ok()) << c.error();
  const VkPhysicalDeviceLimits& lim = (*c)->properties().limits;
  const int max_group = int(std::min(lim.maxComputeWorkGroupSize[0], lim.maxComputeWorkGroupInvocations));
  for (int lanes : {max_group + 1, -1}) {
    auto s = VulkanSolver::create(c->get(), *m, VulkanSolverOptions{false, lanes});
    ASSERT_FALSE(s.ok()) << lanes;
    EXPECT_NE(s.error().find("maxComputeWorkGroupSize"), std::string::npos) << s.error();
  }
  // 24 lanes: three subgroups of 8 on lavapipe's default width, six of 4, two of 16 (one half
  // full): the same solve as the CPU reference's.
  auto s = VulkanSolver::create(c->get(), *m, VulkanSolverOptions{false, 24});
  ASSERT_TRUE(s.ok()) << s.error();
  auto sc = make_scenario(*m, "direct");
  ASSERT_TRUE(sc.ok()) << sc.error();
  auto on_gpu = rest_params(*m), on_cpu = on_gpu;
  auto r = (*s)->solve(*m, sc->bones, sc->constraints, &on_gpu, {});
  ASSERT_TRUE(r.ok()) << r.error();
  GaussNewtonSolver cpu;
  auto rc = cpu.solve(*m, sc->bones, sc->constraints, &on_cpu, {});
  ASSERT_TRUE(rc.ok()) << rc.error();
  EXPECT_NEAR(r->final_energy, rc->final_energy, 1e-4 * rc->final_energy);
  EXPECT_EQ((*c)->validation_messages(), 0) << (*c)->last_validation_message();
}

TEST(VulkanContextTest, BufferViewsCoverTheirBufferAndRefuseFormatsOutsideTheirSet) {
  ContextOptions co;
  co.validation = validation_wanted();
  auto c = VulkanContext::create(co);
  ASSERT_TRUE(c.ok()) << c.error();
  VulkanContext& ctx = **c;
  auto buf = ctx.create_buffer(
      64 * 16, VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT | VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT, MemoryUse::kDevice);
  ASSERT_TRUE(buf.ok()) << buf.error();
  for (VkFormat f : {VK_FORMAT_R32_SFLOAT, VK_FORMAT_R32G32_UINT, VK_FORMAT_R32G32B32A32_SFLOAT}) {
    auto view = ctx.create_buffer_view(*buf, f, f == VK_FORMAT_R32_SFLOAT);
    ASSERT_TRUE(view.ok()) << view.error();
    EXPECT_NE(view->handle(), VkBufferView(VK_NULL_HANDLE));
  }
  auto bad = ctx.create_buffer_view(*buf, VK_FORMAT_R8_UNORM, false);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("unsupported format"), std::string::npos) << bad.error();
  EXPECT_EQ(ctx.validation_messages(), 0) << ctx.last_validation_message();
}

}  // namespace
}  // namespace facesculpt
