#include "mesh.h"

#include <gtest/gtest.h>

#include "test_geometry.h"

namespace facesculpt {
namespace {

using testing::grid;

TEST(MeshTest, NormalsOfAPlaneFaceUp) {
  Mesh m = grid(3);
  for (const Vec3& n : vertex_normals(m.V, m.F)) EXPECT_NEAR(n.z(), 1.0, 1e-12);
  EXPECT_EQ(triangulate(m.F).size(), 18u);
}

TEST(MeshTest, VertexAreasSumToTheSurfacesArea) {
  Mesh m = grid(4, 2.0);  // 8 x 8 mm
  const std::vector<double> A = vertex_areas(m.V, triangulate(m.F));
  double sum = 0;
  for (double a : A) sum += a;
  EXPECT_NEAR(sum, 64.0, 1e-9);
  // An inner vertex stands for a third of its six triangles (2 mm squares cut in two).
  EXPECT_NEAR(A[2 * 5 + 2], 6 * 2.0 / 3, 1e-12);
}

TEST(MeshTest, BoundaryOfAGridIsOneLoopAroundIt) {
  Mesh m = grid(4);
  auto loops = boundary_loops(m.F);
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_EQ(loops[0].size(), 16u);
  // A hole in the middle adds a second loop.
  m.F.erase(m.F.begin() + 5);
  EXPECT_EQ(boundary_loops(m.F).size(), 2u);
}

TEST(MeshTest, SubmeshAndComponents) {
  Mesh a = grid(2), b = grid(1);
  for (Vec3& v : b.V) v.x() += 10;
  Mesh m = a;
  int off = static_cast<int>(a.V.size());
  for (auto& v : b.V) m.V.push_back(v);
  for (auto f : b.F) {
    for (int& v : f) v += off;
    m.F.push_back(f);
  }
  auto big = largest_component(m);
  EXPECT_EQ(big.size(), a.V.size());
  std::vector<int> remap;
  Mesh s = submesh(m, big, &remap);
  EXPECT_EQ(s.V.size(), a.V.size());
  EXPECT_EQ(s.F.size(), a.F.size());
  EXPECT_EQ(remap[off], -1);
}

TEST(MeshTest, TopologyHashSeesAnyFaceChange) {
  Mesh m = grid(3);
  uint64_t h = topology_hash(static_cast<int>(m.V.size()), m.F);
  EXPECT_EQ(h, topology_hash(static_cast<int>(m.V.size()), m.F));
  auto F2 = m.F;
  std::swap(F2[2][0], F2[2][1]);
  EXPECT_NE(h, topology_hash(static_cast<int>(m.V.size()), F2));
  EXPECT_NE(h, topology_hash(static_cast<int>(m.V.size()) + 1, m.F));
}

}  // namespace
}  // namespace facesculpt
