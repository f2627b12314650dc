// Points binned in a uniform grid, for the searches that look at a point's neighbours only:
// the key of the cell `cell` mm wide that holds p, offset by (dx, dy, dz) cells (a hash: two
// cells may share a key, so a search still tests the distance).
//
//   std::unordered_map<int64_t, std::vector<int>> grid;
//   for (int v ...) grid[grid_key(P[v], cell)].push_back(v);
//   for dx, dy, dz in -1..1: grid.find(grid_key(q, cell, dx, dy, dz))
#pragma once

#include <cmath>
#include <cstdint>

#include "mesh.h"

namespace facesculpt {

inline int64_t grid_key(const Vec3& p, double cell, int dx = 0, int dy = 0, int dz = 0) {
  const int64_t x = int64_t(std::floor(p.x() / cell)) + dx, y = int64_t(std::floor(p.y() / cell)) + dy,
                z = int64_t(std::floor(p.z() / cell)) + dz;
  return (x * 73856093) ^ (y * 19349663) ^ (z * 83492791);
}

}  // namespace facesculpt
