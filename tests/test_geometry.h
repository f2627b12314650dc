// Small meshes the geometry tests share.
#pragma once

#include "mesh.h"

namespace facesculpt::testing {

// An n x n grid of quads `step` apart in the z = 0 plane, counter-clockwise seen from +Z:
// (n + 1)^2 vertices, vertex (i, j) at index j (n + 1) + i.
inline Mesh grid(int n, double step = 1.0) {
  Mesh m;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) m.V.push_back(Vec3(i * step, j * step, 0));
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i;
      m.F.push_back({a, a + 1, a + n + 2, a + n + 1});
    }
  return m;
}

// A 10 x 10 mm grid whose middle vertex is pushed across its neighbours: the triangles around
// it turn over, as a crease wall does when two targets move its sides past each other.
struct FoldedGrid {
  Mesh base = grid(10);
  std::vector<Triangle> T = triangulate(base.F);
  std::vector<Vec3> X = base.V;
  FoldedGrid() {
    for (Vec3& p : X) p.z() = 0.02 * p.x() * p.y();  // a gentle shape change everywhere
    X[5 * 11 + 5] += Vec3(1.6, 0, 0);                // past its right neighbour (1 mm away)
  }
};

}  // namespace facesculpt::testing
