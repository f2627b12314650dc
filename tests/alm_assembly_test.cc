// The per-vertex assembly of the CPU reference against AlmProblem's residual blocks: the same
// energy, H and g at perturbed parameters with every kind of term, on any thread count; with the
// bones as unknowns, H's border and corner and g's bone part against numeric derivatives.
#include "solver/alm_assembly.h"

#include <gtest/gtest.h>

#include "model/corpus_reader.h"
#include "model/model_builder.h"
#include "solver/alm_problem.h"
#include "solver/bone_fit.h"
#include "solver/overlap_moments.h"
#include "solver_fixtures.h"

namespace facesculpt {
namespace {

class AlmAssemblyTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto c = read_corpus(TEST_CORPUS_DIR);
    ASSERT_TRUE(c.ok()) << c.error();
    BuildOptions o;
    o.patches = 60;
    auto m = build_model(*c, o);
    ASSERT_TRUE(m.ok()) << m.error();
    model_ = new Model(std::move(*m));
  }
  static void TearDownTestSuite() { delete model_; }
  static Model* model_;
};
Model* AlmAssemblyTest::model_ = nullptr;

double max_block_difference(const BlockSparseMatrix& A, const BlockSparseMatrix& B, double* scale) {
  double d = 0;
  *scale = 0;
  for (size_t i = 0; i < A.cols.size(); ++i)
    for (size_t b = 0; b < A.cols[i].size(); ++b) {
      *scale = std::max(*scale, A.blocks[i][b].cwiseAbs().maxCoeff());
      d = std::max(d, (A.blocks[i][b] - B.blocks[i][b]).cwiseAbs().maxCoeff());
    }
  return d;
}

// testing::mixed_constraints with every third sample's E_A released to a quarter: a drag's region.
TEST_F(AlmAssemblyTest, MatchesTheResidualBlocks) {
  const Model& m = *model_;
  const auto params = testing::jittered_params(m, 21);
  ConstraintSet c = testing::released_constraints(m, 22);
  BoneState bones = rest_bones(m);
  const Eigen::Matrix3d Q = Eigen::AngleAxisd(0.2, Vec3::UnitX()).toRotationMatrix();
  for (Vec3& v : bones.jaw) v = Q * (v - m.jaw.pivot) + m.jaw.pivot;  // an opened jaw
  const OverlapTopology topo = overlap_topology(m);
  const AlmProblem reference(m, bones, c);
  BlockSparseMatrix H_ref = normal_equations_structure(m, reference.block_size());
  Eigen::VectorXd g_ref;
  assemble_normal_equations(reference, params, &H_ref, &g_ref);
  const double e_ref = reference.energy(params);

  BlockSparseMatrix H1 = normal_equations_structure(m, reference.block_size()), H3 = H1;
  Eigen::VectorXd g1, g3;
  AlmWorkspace w1, w3;
  AlmAssembly one(m, bones, c, topo, &w1, 1), three(m, bones, c, topo, &w3, 3);
  EXPECT_EQ(one.residual_count(), reference.residual_count());
  one.normal_equations(params, &H1, &g1);
  EXPECT_NEAR(one.energy(params), e_ref, 1e-11 * e_ref);
  double scale = 0;
  const double dH = max_block_difference(H_ref, H1, &scale);
  EXPECT_LT(dH, 1e-12 * scale) << "H max " << scale;
  EXPECT_LT((g1 - g_ref).cwiseAbs().maxCoeff(), 1e-9 * g_ref.cwiseAbs().maxCoeff());

  // Three threads: the same numbers to the last bit.
  three.normal_equations(params, &H3, &g3);
  EXPECT_EQ(max_block_difference(H1, H3, &scale), 0.0);
  EXPECT_EQ((g1 - g3).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(three.energy(params), one.energy(params));
}

// The overlap's blocks from moments (docs/design.md#overlap-moments) are the per-vertex sums'
// to rounding, block by block, at perturbed parameters (rotated patches, modes away from 0),
// with the same g; and a solve from them ends where the per-vertex one does.
TEST_F(AlmAssemblyTest, TheOverlapFromMomentsIsThePerVertexSum) {
  const Model& m = *model_;
  const auto params = testing::jittered_params(m, 41, 0.05, 0.8);
  ConstraintSet c = testing::released_constraints(m, 42);
  const BoneState bones = rest_bones(m);
  const OverlapTopology topo = overlap_topology(m);
  const OverlapMoments moments = overlap_moments(m, topo, 2);
  EXPECT_EQ(moments.n.size(), m.patches.size() + topo.pairs.size());
  AlmWorkspace w1, w2;
  AlmAssembly per_vertex(m, bones, c, topo, &w1, 2), from_moments(m, bones, c, topo, &w2, 2, &moments);
  BlockSparseMatrix H1 = normal_equations_structure(m, 6 + m.modes), H2 = H1;
  Eigen::VectorXd g1, g2;
  per_vertex.normal_equations(params, &H1, &g1);
  from_moments.normal_equations(params, &H2, &g2);
  double scale = 0;
  const double dH = max_block_difference(H1, H2, &scale);
  const double dg = (g1 - g2).cwiseAbs().maxCoeff(), g_scale = g1.cwiseAbs().maxCoeff();
  std::printf("moments against per vertex: H within %.3g (of %.3g), g within %.3g (of %.3g)\n", dH, scale, dg, g_scale);
  EXPECT_LT(dH, 1e-10 * scale);
  EXPECT_LT(dg, 1e-10 * g_scale);
  EXPECT_GT(scale, 0);

  std::vector<PatchParams> a = params, b = params;
  GaussNewtonSolver moments_solver, vertex_solver(OverlapAssembly::kPerVertex);
  SolveOptions o;
  o.threads = 2;
  auto ra = moments_solver.solve(m, bones, c, &a, o);
  auto rb = vertex_solver.solve(m, bones, c, &b, o);
  ASSERT_TRUE(ra.ok() && rb.ok());
  std::printf("solves: energy %.9g from moments, %.9g per vertex; %d and %d GN its\n", ra->final_energy,
              rb->final_energy, ra->gn_iterations, rb->gn_iterations);
  EXPECT_NEAR(ra->final_energy, rb->final_energy, 1e-6 * rb->final_energy);
}

// The bones as unknowns: g_c is half the energy's derivative in c (central differences, with
// every term, released samples among them); the corner is g_c's derivative in c (J_c does not
// depend on c, so that is J_c^T J_c exactly); the border is J_p^T J_c, with J_p the residual
// blocks' own Jacobian and J_c the residuals' numeric derivative in c.
TEST_F(AlmAssemblyTest, TheBonesBorderAndCornerAreTheEnergysDerivatives) {
  const Model& m = *model_;
  const auto params = testing::jittered_params(m, 31);
  ConstraintSet c = testing::released_constraints(m, 32);
  const BoneState bones = testing::with_bone_unknowns(m, &c);
  const int C = c.bones.count(), n = 6 + m.modes, K = int(m.patches.size());
  ASSERT_GT(C, 2);
  // The skin at the start a little away from params, so that the released samples' bone side
  // reads another skin than the one the energy is taken at.
  const auto start = testing::jittered_params(m, 33, 0.02);
  const Eigen::VectorXd at = testing::off_c0(c.bones);

  const OverlapTopology topo = overlap_topology(m);
  AlmWorkspace w;
  AlmAssembly problem(m, bones, c, topo, &w, 2);
  problem.anchor_released(start);
  auto gradient = [&](const Eigen::VectorXd& x, Eigen::VectorXd* g, BlockSparseMatrix* H) {
    problem.set_bone_coefficients(x);
    problem.normal_equations(params, H, g);
  };
  auto energy = [&](const Eigen::VectorXd& x) {
    problem.set_bone_coefficients(x);
    return problem.energy(params);
  };
  BlockSparseMatrix H = normal_equations_structure(m, n), Hh = H;
  Eigen::VectorXd g, gu, gd;
  gradient(at, &g, &H);
  ASSERT_EQ(g.size(), K * n + C);
  ASSERT_EQ(H.border.rows(), K * n);
  ASSERT_EQ(H.corner.rows(), C);
  constexpr double h = 1e-4;
  double worst_g = 0, worst_corner = 0;
  for (int k = 0; k < C; ++k) {
    Eigen::VectorXd up = at, down = at;
    up[k] += h;
    down[k] -= h;
    const double dE = (energy(up) - energy(down)) / (2 * h);
    worst_g = std::max(worst_g, std::abs(g[K * n + k] - 0.5 * dE));
    gradient(up, &gu, &Hh);
    gradient(down, &gd, &Hh);
    const Eigen::VectorXd dg = (gu.tail(C) - gd.tail(C)) / (2 * h);
    worst_corner = std::max(worst_corner, (H.corner.col(k) - dg).cwiseAbs().maxCoeff());
  }
  const double g_scale = g.tail(C).cwiseAbs().maxCoeff(), corner_scale = H.corner.cwiseAbs().maxCoeff();
  std::printf("bones: g_c %.3g off (of %.3g), corner %.3g off (of %.3g)\n", worst_g, g_scale, worst_corner,
              corner_scale);
  EXPECT_LT(worst_g, 1e-6 * g_scale);
  EXPECT_LT(worst_corner, 1e-6 * corner_scale);
  EXPECT_LT((H.corner - H.corner.transpose()).cwiseAbs().maxCoeff(), 1e-12 * corner_scale);

  // The border: the residual blocks with the bones at `at`, numerically differentiated in c.
  ConstraintSet sparse = c;
  sparse.weights.overlap = 0;  // the border comes from the anatomy alone; this keeps J small
  AlmProblem blocks(m, bones, sparse);
  AlmAssembly few(m, bones, sparse, topo, &w, 1);
  few.set_bone_coefficients(at);
  few.normal_equations(params, &Hh, &gu);
  blocks.set_bone_coefficients(at);
  const Eigen::MatrixXd Jp = blocks.dense_jacobian(params);
  Eigen::MatrixXd Jc(Jp.rows(), C);
  for (int k = 0; k < C; ++k) {
    Eigen::VectorXd up = at, down = at;
    up[k] += h;
    down[k] -= h;
    blocks.set_bone_coefficients(up);
    const Eigen::VectorXd ru = blocks.residual_vector(params);
    blocks.set_bone_coefficients(down);
    Jc.col(k) = (ru - blocks.residual_vector(params)) / (2 * h);
  }
  const Eigen::MatrixXd border = Jp.transpose() * Jc;
  const double border_scale = border.cwiseAbs().maxCoeff();
  std::printf("bones: border %.3g off (of %.3g)\n", (Hh.border - border).cwiseAbs().maxCoeff(), border_scale);
  EXPECT_GT(border_scale, 0);
  EXPECT_LT((Hh.border - border).cwiseAbs().maxCoeff(), 1e-6 * border_scale);
}

TEST_F(AlmAssemblyTest, TopologyPairsEveryOwnerPairOnce) {
  const Model& m = *model_;
  const OverlapTopology topo = overlap_topology(m);
  size_t expected = 0;
  for (size_t v = 0; v + 1 < topo.owner_offset.size(); ++v) {
    const size_t c = topo.owner_offset[v + 1] - topo.owner_offset[v];
    expected += c * (c - 1) / 2;
  }
  EXPECT_EQ(topo.shared.size(), expected);
  ASSERT_GT(topo.pairs.size(), m.patches.size());
  for (size_t p = 0; p < topo.pairs.size(); ++p) {
    const auto [a, b] = topo.pairs[p];
    EXPECT_LT(a, b);
    const auto& nb = m.patches[a].neighbours;
    EXPECT_TRUE(std::binary_search(nb.begin(), nb.end(), b)) << a << " " << b;
    for (int s = topo.pair_offset[p]; s < topo.pair_offset[p + 1]; ++s)
      EXPECT_EQ(topo.entry_vertex[topo.shared[s][0]], topo.entry_vertex[topo.shared[s][1]]);
  }
  EXPECT_EQ(topo.fingerprint, overlap_fingerprint(m));
  Model other = m;
  other.patches[0].vertices.pop_back();
  EXPECT_NE(overlap_fingerprint(other), topo.fingerprint);
}

}  // namespace
}  // namespace facesculpt
