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

}  // namespace facesculpt::testing
