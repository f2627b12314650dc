#include "model/subdivision.h"

#include <gtest/gtest.h>

namespace facesculpt {
namespace {

TEST(SubdivisionTest, CatmullClarkOfAQuadGridKeepsPlanesAndCountsRight) {
  // 3 x 3 grid of quads in z = 0: 16 vertices, 24 edges, 9 faces.
  std::vector<Vec3> V;
  std::vector<std::vector<int>> F;
  for (int j = 0; j <= 3; ++j)
    for (int i = 0; i <= 3; ++i) V.push_back({double(i), double(j), 0});
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) F.push_back({j * 4 + i, j * 4 + i + 1, (j + 1) * 4 + i + 1, (j + 1) * 4 + i});
  Subdivision s = catmull_clark(16, F);
  EXPECT_EQ(s.S.rows(), 16 + 24 + 9);
  EXPECT_EQ(s.F.size(), 36u);
  // Every row is an affine combination (weights sum to 1), so a plane stays a plane.
  std::vector<Vec3> W = subdivide_positions(s, V);
  for (const Vec3& w : W) EXPECT_NEAR(w.z(), 0, 1e-12);
  for (Eigen::Index r = 0; r < s.S.rows(); ++r) EXPECT_NEAR(s.S.row(r).sum(), 1.0, 1e-12);
  // An interior vertex of a regular grid stays put; a boundary edge point is its midpoint.
  EXPECT_LT((W[5] - V[5]).norm(), 1e-12);
  // Two levels compose: ~16x the faces.
  Subdivision s2 = catmull_clark(16, F, 2);
  EXPECT_EQ(s2.F.size(), 144u);
  EXPECT_EQ(s2.S.cols(), 16);
}

// Texture coordinates refine with the positions' stencil: on a flat grid whose UV is its (x, y)
// scaled, every refined vertex keeps UV = its refined (x, y) scaled, so the texture stays put.
TEST(SubdivisionTest, UvsFollowThePositionsStencil) {
  std::vector<Vec3> V;
  std::vector<Vec2> uv;
  std::vector<std::vector<int>> F;
  for (int j = 0; j <= 3; ++j)
    for (int i = 0; i <= 3; ++i) {
      V.push_back({double(i), double(j), 0});
      uv.push_back({i / 3.0, j / 3.0});
    }
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) F.push_back({j * 4 + i, j * 4 + i + 1, (j + 1) * 4 + i + 1, (j + 1) * 4 + i});
  Subdivision s = catmull_clark(16, F, 2);
  const std::vector<Vec3> W = subdivide_positions(s, V);
  const std::vector<Vec2> T = subdivide_uvs(s, uv);
  ASSERT_EQ(T.size(), W.size());
  for (size_t i = 0; i < W.size(); ++i) {
    EXPECT_NEAR(T[i].x(), W[i].x() / 3.0, 1e-12);
    EXPECT_NEAR(T[i].y(), W[i].y() / 3.0, 1e-12);
  }
}

// Levels of detail: from the refined quads, the polygons they came from (quads and a triangle
// here), and from two levels down the first level; anything else is refused.
TEST(SubdivisionTest, CoarserFacesGiveBackTheLevelBelow) {
  const std::vector<std::vector<int>> F = {{0, 1, 4, 3}, {1, 2, 5, 4}, {3, 4, 6}, {4, 5, 7, 6}};
  const Subdivision one = catmull_clark(8, F), two = catmull_clark(8, F, 2);
  auto back = coarser_faces(one.F);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(*back, F);
  auto mid = coarser_faces(two.F);
  ASSERT_TRUE(mid.ok()) << mid.error();
  EXPECT_EQ(*mid, one.F);
  EXPECT_FALSE(coarser_faces(F).ok());                             // a triangle: not quads
  EXPECT_FALSE(coarser_faces({{0, 1, 2, 3}, {4, 5, 1, 0}}).ok());  // corners above a face point
}

}  // namespace
}  // namespace facesculpt
