#include "mesh_folds.h"

#include <gtest/gtest.h>

#include "test_geometry.h"

namespace facesculpt {
namespace {

using testing::FoldedGrid;

TEST(MeshFoldsTest, APushedVertexTurnsAndFoldsTheTrianglesAroundIt) {
  FoldedGrid g;
  const auto turned = turned_triangles(g.T, g.X, g.base.V);
  const auto folded = folded_triangles(g.T, triangle_neighbours(g.T), g.X);
  int nt = 0, nf = 0;
  for (size_t t = 0; t < g.T.size(); ++t) nt += turned[t], nf += folded[t];
  EXPECT_GT(nt, 0);
  EXPECT_GT(nf, 0);
  for (char f : folded_triangles(g.T, triangle_neighbours(g.T), g.base.V)) EXPECT_EQ(f, 0);
}

}  // namespace
}  // namespace facesculpt
