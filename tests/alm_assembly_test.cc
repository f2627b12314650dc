// The per-vertex assembly of the CPU reference against AlmProblem's residual blocks: the same
// energy, H and g at perturbed parameters with every kind of term, on any thread count.
#include <gtest/gtest.h>

#include "model/corpus_reader.h"
#include "model/model_builder.h"
#include "solver/alm_assembly.h"
#include "solver/alm_problem.h"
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

TEST_F(AlmAssemblyTest, MatchesTheResidualBlocks) {
  const Model& m = *model_;
  const auto params = testing::jittered_params(m, 21);
  ConstraintSet c = testing::mixed_constraints(m, 22);
  c.anatomy_scale.assign(m.samples.size(), 1.0);
  for (size_t j = 0; j < c.anatomy_scale.size(); j += 3) c.anatomy_scale[j] = 0.25;  // a released region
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
