#include "corpus/fold_relaxation.h"

#include <gtest/gtest.h>

#include "mesh_folds.h"
#include "test_geometry.h"

namespace facesculpt {
namespace {

using testing::FoldedGrid;

TEST(FoldRelaxationTest, TakesTheFoldOutAndLeavesTheRestOfTheShape) {
  FoldedGrid g;
  const std::vector<Vec3> drawn = g.X;
  const FoldRelaxation r = relax_folds(g.T, g.base.V, &g.X);
  EXPECT_GT(r.bad_before, 0);
  EXPECT_EQ(r.bad_after, 0);
  const auto turned = turned_triangles(g.T, g.X, g.base.V);
  const auto folded = folded_triangles(g.T, triangle_neighbours(g.T), g.X);
  for (size_t t = 0; t < g.T.size(); ++t) {
    EXPECT_EQ(turned[t], 0) << t;
    EXPECT_EQ(folded[t], 0) << t;
  }
  // Only the fold's neighbourhood moves, and by less than the push that made it.
  for (size_t v = 0; v < g.X.size(); ++v) {
    const Vec3 p = g.base.V[v];
    if (std::abs(p.x() - 5) > 4 || std::abs(p.y() - 5) > 4) EXPECT_EQ(g.X[v], drawn[v]) << v;
  }
  EXPECT_GT(r.largest_move_mm, 0);
  EXPECT_LT(r.largest_move_mm, 1.6);
}

TEST(FoldRelaxationTest, AFoldFreeShapeIsLeftAsItIs) {
  FoldedGrid g;
  g.X[5 * 11 + 5] = g.base.V[5 * 11 + 5];
  g.X[5 * 11 + 5].z() = 0.02 * 25;
  const std::vector<Vec3> drawn = g.X;
  const FoldRelaxation r = relax_folds(g.T, g.base.V, &g.X);
  EXPECT_EQ(r.bad_before, 0);
  EXPECT_EQ(r.vertices_moved, 0);
  EXPECT_EQ(g.X, drawn);
}

}  // namespace
}  // namespace facesculpt
