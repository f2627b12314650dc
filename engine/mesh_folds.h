// Where a triangle mesh folds: triangles turned over against a reference shape of the same
// topology, and triangles folded back onto their own surface. Both the stand-in corpus (which
// must not fold) and the edit-sequence eval (which counts folds after each edit) use them.
#pragma once

#include <vector>

#include "mesh.h"

namespace facesculpt {

// n_t = (x_b - x_a) x (x_c - x_a): triangle t's normal times twice its area.
inline Vec3 area_normal(const std::vector<Vec3>& X, const Triangle& t) {
  return (X[t.b] - X[t.a]).cross(X[t.c] - X[t.a]);
}

// Each triangle's edge neighbours (the other triangles that share one of its edges).
//   T  #T triangles
// Returns #T lists of triangle indices.
std::vector<std::vector<int>> triangle_neighbours(const std::vector<Triangle>& T);

// turned[t] = 1 where n_t(X) . n_t(R) <= 0: triangle t's normal on X is turned 90 degrees or more
// against its normal on the reference R (same vertex count and topology).
//   X, R  #V vertex positions
std::vector<char> turned_triangles(const std::vector<Triangle>& T, const std::vector<Vec3>& X,
                                   const std::vector<Vec3>& R);

// folded[t] = 1 where n_t . sum_{u in neighbours(t)} n_u <= 0 (unnormalized, so area-weighted):
// the triangle faces away from the surface around it. A crease wall may turn far from a
// reference without folding; a fold an artist sees is this.
//   neighbours  from triangle_neighbours(T)
std::vector<char> folded_triangles(const std::vector<Triangle>& T, const std::vector<std::vector<int>>& neighbours,
                                   const std::vector<Vec3>& X);

}  // namespace facesculpt
