#include "model/patch_layout.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>

#include "test_geometry.h"

namespace facesculpt {
namespace {

// A 30 x 30 mm grid centred on the origin, and its mirror map through x = 0.
struct CentredGrid {
  static constexpr int n = 30;
  Mesh mesh = testing::grid(n);
  std::vector<int> mirror;
  CentredGrid() {
    for (Vec3& p : mesh.V) p -= Vec3(n / 2.0, n / 2.0, 0);
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) mirror.push_back(j * (n + 1) + (n - i));
  }
};

// vertex -> (patch -> blending weight)
std::vector<std::map<int, double>> weights_by_vertex(const PatchLayout& L, size_t n) {
  std::vector<std::map<int, double>> out(n);
  for (size_t k = 0; k < L.vertices.size(); ++k)
    for (size_t i = 0; i < L.vertices[k].size(); ++i) out[L.vertices[k][i]][static_cast<int>(k)] = L.weight[k][i];
  return out;
}

TEST(PatchLayoutTest, WeightsOfEveryVertexSumToOneAndCoresLieInTheirPatches) {
  CentredGrid g;
  LayoutOptions opt;
  opt.patches = 12;
  const PatchLayout L = layout_patches(g.mesh.V, g.mesh.F, opt);
  ASSERT_EQ(L.vertices.size(), 12u);
  const auto w = weights_by_vertex(L, g.mesh.V.size());
  for (size_t v = 0; v < w.size(); ++v) {
    double sum = 0;
    for (auto [k, wk] : w[v]) sum += wk;
    EXPECT_NEAR(sum, 1.0, 1e-12) << "vertex " << v;
    EXPECT_TRUE(w[v].count(L.core[v])) << "vertex " << v << " is missing from its core's patch";
  }
}

// The patches whose core's centre lies in a region reach further (more vertices); the others
// keep their vertices, and far from the region the weights are the plain layout's.
TEST(PatchLayoutTest, ARegionWidensTheBandOfItsPatchesOnly) {
  CentredGrid g;
  LayoutOptions plain;
  plain.patches = 16;
  LayoutOptions wide = plain;
  const Vec3 centre(-8, 0, 0);
  wide.regions.push_back({centre, 6.0, 1.5});
  const PatchLayout A = layout_patches(g.mesh.V, g.mesh.F, plain);
  const PatchLayout B = layout_patches(g.mesh.V, g.mesh.F, wide);
  ASSERT_EQ(A.core, B.core);
  int widened = 0;
  for (int k = 0; k < 16; ++k) {
    Vec3 c = Vec3::Zero();
    int n = 0;
    for (size_t v = 0; v < A.core.size(); ++v)
      if (A.core[v] == k) c += g.mesh.V[v], ++n;
    if ((c / n - centre).norm() <= 6.0) {
      ++widened;
      EXPECT_GT(B.vertices[k].size(), 1.5 * A.vertices[k].size()) << "patch " << k;
    } else {
      EXPECT_EQ(B.vertices[k], A.vertices[k]) << "patch " << k;
    }
  }
  EXPECT_GE(widened, 1);
  const auto wa = weights_by_vertex(A, g.mesh.V.size());
  const auto wb = weights_by_vertex(B, g.mesh.V.size());
  int far = 0;
  for (size_t v = 0; v < g.mesh.V.size(); ++v) {
    if ((g.mesh.V[v] - centre).norm() <= 22) continue;
    ++far;
    ASSERT_EQ(wa[v].size(), wb[v].size()) << "vertex " << v;
    for (auto [k, w] : wa[v]) EXPECT_NEAR(wb[v].at(k), w, 1e-12) << "vertex " << v << ", patch " << k;
  }
  EXPECT_GT(far, 0);
}

// With the mirror map and mirrored regions, each patch is its partner's mirror image.
TEST(PatchLayoutTest, MirroredRegionsKeepTheLayoutMirrorSymmetric) {
  CentredGrid g;
  LayoutOptions opt;
  opt.patches = 15;  // odd: one patch on the midline
  opt.mirror = g.mirror;
  opt.regions = {{Vec3(-8, 2, 0), 6.0, 1.5}, {Vec3(8, 2, 0), 6.0, 1.5}};
  const PatchLayout L = layout_patches(g.mesh.V, g.mesh.F, opt);
  ASSERT_EQ(L.partner.size(), 15u);
  const auto w = weights_by_vertex(L, g.mesh.V.size());
  for (size_t v = 0; v < w.size(); ++v) {
    const auto& mirrored = w[g.mirror[v]];
    ASSERT_EQ(w[v].size(), mirrored.size()) << "vertex " << v;
    for (auto [k, wk] : w[v]) EXPECT_NEAR(mirrored.at(L.partner[k]), wk, 1e-12) << "vertex " << v << ", patch " << k;
  }
}

}  // namespace
}  // namespace facesculpt
