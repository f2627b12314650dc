// The device layout (compute/device_layout) against the model it packs, on the CPU alone: the
// sizes and offsets the kernels index with, and the invariants they rely on (every block of H
// has one owner, shared entries name the same vertex, samples grouped by patch).
#include "device_layout.h"

#include <gtest/gtest.h>

#include <set>

#include "fixture_model.h"
#include "mesh.h"
#include "solve_inputs.h"
#include "solver/gauss_newton.h"
#include "solver_fixtures.h"

namespace facesculpt {
namespace {

class DeviceLayoutTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto m = testing::fixture_model();
    ASSERT_TRUE(m.ok()) << m.error();
    model_ = std::make_unique<Model>(std::move(*m));
    auto l = make_device_layout(*model_);
    ASSERT_TRUE(l.ok()) << l.error();
    layout_ = std::make_unique<DeviceLayout>(std::move(*l));
  }
  static void TearDownTestSuite() {
    layout_.reset();
    model_.reset();
  }
  static inline std::unique_ptr<Model> model_;
  static inline std::unique_ptr<DeviceLayout> layout_;
};

TEST_F(DeviceLayoutTest, SizesFollowTheModel) {
  const Model& m = *model_;
  const DeviceLayout& L = *layout_;
  ASSERT_EQ(L.K, 60u);
  EXPECT_EQ(L.M, uint32_t(m.modes));
  EXPECT_EQ(L.N, 6 + L.M);
  EXPECT_EQ(L.PS, 12 + L.M);
  EXPECT_EQ(L.V, m.mean_face.size());
  EXPECT_EQ(L.S, m.samples.size());
  size_t entries = 0, neighbours = 0;
  for (const Patch& p : m.patches) entries += p.vertices.size(), neighbours += p.neighbours.size();
  EXPECT_EQ(L.E, entries);
  EXPECT_EQ(2 * L.P, neighbours);  // each pair once, a < b
  EXPECT_EQ(L.patch_info.size(), 4 * L.K);
  EXPECT_EQ(L.entry_mean.size(), 4 * L.E);
  EXPECT_EQ(L.entry_modes.size(), 4 * L.E * L.M);
  EXPECT_EQ(L.entry_info.size(), 2 * L.E);
  EXPECT_EQ(L.owner_offset.size(), L.V + 1);
  EXPECT_EQ(L.owner_offset.back(), L.E);
  EXPECT_EQ(L.owner_entry.size(), L.E);
  EXPECT_EQ(L.pair_info.size(), 4 * L.P);
  EXPECT_EQ(L.block_row.back(), L.K + 2 * L.P);
  EXPECT_EQ(L.block_col.size(), 2 * (L.K + 2 * L.P));
  EXPECT_EQ(L.sample_info.size(), 4 * L.S);
  EXPECT_EQ(L.sample_data.size(), L.S * (1 + 7 * L.M));
  EXPECT_EQ(L.inv_variance.size(), L.K * L.M);
  const size_t T = triangulate(m.faces).size();
  EXPECT_EQ(L.triangles.size(), 4 * T);
  EXPECT_EQ(L.vertex_tri_offset.back(), 3 * T);
  EXPECT_EQ(L.vertex_groups(), (L.V + 63) / 64);
  EXPECT_EQ(L.partial_count(), L.K + L.vertex_groups());
}

TEST_F(DeviceLayoutTest, EntriesAndOwnersIndexThePatches) {
  const Model& m = *model_;
  const DeviceLayout& L = *layout_;
  for (uint32_t k = 0; k < L.K; ++k) {
    const Patch& p = m.patches[k];
    ASSERT_EQ(L.patch_info[4 * k + 1], p.vertices.size());
    if (k + 1 < L.K) { EXPECT_EQ(L.patch_info[4 * (k + 1)], L.patch_info[4 * k] + p.vertices.size()); }
    for (size_t i = 0; i < p.vertices.size(); ++i) {
      const uint32_t e = L.patch_info[4 * k] + uint32_t(i);
      EXPECT_EQ(L.entry_info[2 * e], uint32_t(p.vertices[i]));
      EXPECT_EQ(L.entry_info[2 * e + 1], k);
      EXPECT_EQ(L.entry_mean[4 * e + 1], float(p.mean(i, 1)));
      EXPECT_EQ(L.entry_mean[4 * e + 3], float(p.weight[i]));
      EXPECT_EQ(L.entry_modes[(size_t(e) * L.M + L.M - 1) * 4 + 2], float(p.modes(3 * i + 2, L.M - 1)));
    }
  }
  // Each vertex's owners are the patches holding it, and their blend weights sum to 1.
  uint64_t rows = 0;
  for (uint32_t v = 0; v < L.V; ++v) {
    double w = 0;
    L.for_each_owner(v, [&](uint32_t k, uint32_t local) {
      EXPECT_EQ(m.patches[k].vertices[local], int(v));
      w += m.patches[k].weight[local];
    });
    const uint64_t c = L.owner_count(v);
    if (c) { EXPECT_NEAR(w, 1.0, 1e-6) << "vertex " << v; }
    rows += c > 1 ? 3 * c * (c - 1) / 2 : 0;
  }
  EXPECT_EQ(L.overlap_rows, rows);
  EXPECT_GT(rows, 0u);
}

TEST_F(DeviceLayoutTest, BlocksMatchTheCpuStructureAndHaveOneOwnerEach) {
  const DeviceLayout& L = *layout_;
  const BlockSparseMatrix H = normal_equations_structure(*model_, int(L.N));
  std::vector<int> owners(L.K + 2 * L.P, 0);
  for (uint32_t k = 0; k < L.K; ++k) {
    std::vector<int> cols;
    for (uint32_t b = L.block_row[k]; b < L.block_row[k + 1]; ++b) {
      cols.push_back(int(L.block_col[2 * b]));
      ++owners[L.block_col[2 * b + 1]];
      if (L.block_col[2 * b] == k) {
        EXPECT_EQ(L.block_col[2 * b + 1], k);  // the diagonal block is k
      }
    }
    EXPECT_EQ(cols, H.cols[k]) << "block row " << k;
  }
  for (int c : owners) EXPECT_EQ(c, 1);
  size_t shared = 0;
  for (uint32_t p = 0; p < L.P; ++p) {
    const uint32_t a = L.pair_info[4 * p], b = L.pair_info[4 * p + 1];
    EXPECT_LT(a, b);
    EXPECT_EQ(L.pair_info[4 * p + 2], shared);
    for (uint32_t i = 0; i < L.pair_info[4 * p + 3]; ++i) {
      const uint32_t ea = L.pair_shared[2 * (shared + i)], eb = L.pair_shared[2 * (shared + i) + 1];
      EXPECT_EQ(L.entry_info[2 * ea], L.entry_info[2 * eb]);  // the same vertex
      EXPECT_EQ(L.entry_info[2 * ea + 1], a);
      EXPECT_EQ(L.entry_info[2 * eb + 1], b);
    }
    shared += L.pair_info[4 * p + 3];
  }
  EXPECT_EQ(2 * shared, L.pair_shared.size());
}

TEST_F(DeviceLayoutTest, SamplesAreGroupedByPatch) {
  const Model& m = *model_;
  const DeviceLayout& L = *layout_;
  std::set<int> seen(L.sample_order.begin(), L.sample_order.end());
  EXPECT_EQ(seen.size(), L.S);  // a permutation
  uint32_t counted = 0;
  for (uint32_t k = 0; k < L.K; ++k) {
    const uint32_t first = L.patch_info[4 * k + 2], count = L.patch_info[4 * k + 3];
    counted += count;
    for (uint32_t j = first; j < first + count; ++j) {
      const AnatomicalSample& s = m.samples[L.sample_order[j]];
      EXPECT_EQ(uint32_t(s.patch), k);
      EXPECT_EQ(L.sample_info[4 * j + 1], k);
      EXPECT_EQ(L.entry_info[2 * L.sample_info[4 * j]], uint32_t(s.vertex));
      EXPECT_EQ(L.sample_data[size_t(j) * L.SD], float(s.thickness));
    }
  }
  EXPECT_EQ(counted, L.S);
}

TEST_F(DeviceLayoutTest, ConstraintTermsCountEveryOwner) {
  const DeviceLayout& L = *layout_;
  const ConstraintSet c = testing::mixed_constraints(*model_, 4);
  const auto records = pack_constraints(c);
  ASSERT_EQ(records.size(), c.positions.size() + c.projections.size());
  EXPECT_EQ(records.back().vertex_kind, uint32_t(c.projections.back().vertex) | gpu::kProjectionBit);
  const auto terms = pack_terms(L, records, c.weights);
  size_t owners = 0;
  for (const auto& r : records) owners += L.owner_count(r.vertex_kind & ~gpu::kProjectionBit);
  EXPECT_EQ(terms[L.K], owners);
  EXPECT_EQ(terms.size(), L.K + 1 + 2 * owners);
  EnergyWeights no_projection = c.weights;
  no_projection.projection = 0;  // no terms for a kind with weight 0
  EXPECT_LT(pack_terms(L, records, no_projection)[L.K], owners);
  // Parameters survive packing (to float).
  const auto params = testing::jittered_params(*model_, 2);
  const auto back = unpack_params(L, pack_params(L, params).data());
  EXPECT_NEAR(back[7].t.y(), params[7].t.y(), 1e-4);
  EXPECT_NEAR(back[7].alpha[1], params[7].alpha[1], 1e-6);
}

// The overlap moments hold what the assembly kernels contract: for any shapes alpha_a, alpha_b,
// sum s u_b u_a^T = sum_ij beta_b,i beta_a,j X_ij with u = U + D alpha, beta = (1, alpha), and
// likewise the first moments and the weight, over a pair's shared vertices (s = 1) and over a
// patch's own vertices (s = owners - 1).
TEST_F(DeviceLayoutTest, OverlapMomentsReproduceTheSumsOverTheVertices) {
  const DeviceLayout& L = *layout_;
  const uint32_t l = L.M + 1, MS = L.moment_size();
  ASSERT_EQ(L.overlap_moments.size(), size_t(L.K + L.P) * MS);
  Eigen::VectorXd aa(L.M), ab(L.M);
  for (uint32_t m = 0; m < L.M; ++m) aa[m] = 0.3 * m - 0.5, ab[m] = 0.7 - 0.2 * m;
  auto u = [&](uint32_t e, const Eigen::VectorXd& alpha) {
    Eigen::Vector3d x(L.entry_mean[4 * e], L.entry_mean[4 * e + 1], L.entry_mean[4 * e + 2]);
    for (uint32_t m = 0; m < L.M; ++m)
      for (int c = 0; c < 3; ++c) x[c] += alpha[m] * L.entry_modes[(size_t(e) * L.M + m) * 4 + c];
    return x;
  };
  auto check = [&](uint32_t record, const std::vector<std::pair<uint32_t, uint32_t>>& pairs,
                   const std::vector<double>& s) {
    Eigen::Matrix3d want = Eigen::Matrix3d::Zero(), got = Eigen::Matrix3d::Zero();
    Eigen::Vector3d want_a = Eigen::Vector3d::Zero(), got_a = Eigen::Vector3d::Zero();
    double want_n = 0;
    for (size_t q = 0; q < pairs.size(); ++q) {
      want += s[q] * u(pairs[q].second, ab) * u(pairs[q].first, aa).transpose();
      want_a += s[q] * u(pairs[q].first, aa);
      want_n += s[q];
    }
    const float* rec = L.overlap_moments.data() + size_t(record) * MS;  // vec4s
    for (uint32_t i = 0; i < l; ++i) {
      const double bi = i == 0 ? 1.0 : ab[i - 1];
      const double ai = i == 0 ? 1.0 : aa[i - 1];
      for (int c = 0; c < 3; ++c) got_a[c] += ai * rec[4 * (3 * l * l + i) + c];
      for (uint32_t j = 0; j < l; ++j) {
        const double aj = j == 0 ? 1.0 : aa[j - 1];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) got(r, c) += bi * aj * rec[4 * (3 * (i * l + j) + r) + c];
      }
    }
    const double scale = std::max(1.0, want.cwiseAbs().maxCoeff());
    EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 1e-4 * scale) << "record " << record;
    EXPECT_LT((got_a - want_a).cwiseAbs().maxCoeff(), 1e-4 * std::max(1.0, want_a.cwiseAbs().maxCoeff()));
    EXPECT_FLOAT_EQ(rec[4 * (3 * l * l + 2 * l)], float(want_n)) << "record " << record;
  };
  for (uint32_t p = 0; p < L.P; p += std::max(1u, L.P / 7)) {
    std::vector<std::pair<uint32_t, uint32_t>> shared;
    for (uint32_t i = L.pair_info[4 * p + 2]; i < L.pair_info[4 * p + 2] + L.pair_info[4 * p + 3]; ++i)
      shared.push_back({L.pair_shared[2 * i], L.pair_shared[2 * i + 1]});
    ASSERT_FALSE(shared.empty());
    check(L.K + p, shared, std::vector<double>(shared.size(), 1.0));
  }
  ab = aa;  // a patch with itself
  for (uint32_t k = 0; k < L.K; k += std::max(1u, L.K / 7)) {
    std::vector<std::pair<uint32_t, uint32_t>> own;
    std::vector<double> s;
    for (uint32_t e = L.patch_info[4 * k]; e < L.patch_info[4 * k] + L.patch_info[4 * k + 1]; ++e) {
      own.push_back({e, e});
      const uint32_t c = L.owner_count(L.entry_info[2 * e]);
      s.push_back(c >= 2 ? c - 1.0 : 0.0);
    }
    check(k, own, s);
  }
}

TEST(DeviceLayoutRefusals, ModelsTheKernelsCannotTake) {
  Model none;
  none.modes = 5;
  EXPECT_FALSE(make_device_layout(none).ok());
  Model many;
  many.modes = int(gpu::kMaxModes) + 1;
  auto r = make_device_layout(many);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("1 to 10 are supported"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace facesculpt
