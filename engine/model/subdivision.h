// Catmull-Clark subdivision as a linear map, so that one stencil refines every subject of a
// corpus identically: V' = S V.
#pragma once

#include <Eigen/Sparse>
#include <vector>

#include "mesh.h"
#include "model/helper_mesh.h"
#include "result.h"

namespace facesculpt {

struct Subdivision {
  Eigen::SparseMatrix<double, Eigen::RowMajor> S;  // #V' by #V
  std::vector<std::vector<int>> F;                 // refined quads
};

// One Catmull-Clark step on polygons F over `vertex_count` vertices. New vertices are ordered
// [old vertices, edge points, face points], so old vertex indices (landmarks) stay valid.
// Boundary edges and vertices follow the cubic B-spline curve rules (crease boundary).
Subdivision catmull_clark(int vertex_count, const std::vector<std::vector<int>>& F);

// Applies `levels` steps; returns the composed stencil and the final faces.
Subdivision catmull_clark(int vertex_count, const std::vector<std::vector<int>>& F, int levels);

// The polygons of one level coarser than `F`, which catmull_clark made (per coarse polygon, one
// quad per corner: {corner, next edge point, face point, previous edge point}): the level below,
// over the first vertices, for levels of detail. Refused where `F` is not of that form.
Result<std::vector<std::vector<int>>> coarser_faces(const std::vector<std::vector<int>>& F);

std::vector<Vec3> subdivide_positions(const Subdivision& s, const std::vector<Vec3>& V);

// Texture coordinates (#V by 2) by the same stencil as the positions, so that a refined vertex
// sits at the same place of the texture as of the surface (#V' by 2). Across a UV seam the
// template has one coordinate per vertex (docs/model.md#uv), and the refined seam faces
// interpolate between the two sides as the coarse ones do.
std::vector<Vec2> subdivide_uvs(const Subdivision& s, const std::vector<Vec2>& uv);

}  // namespace facesculpt
