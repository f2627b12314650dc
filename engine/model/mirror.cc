#include "model/mirror.h"

#include <algorithm>
#include <tuple>
#include <unordered_map>

#include "bvh.h"
#include "grid_key.h"

namespace facesculpt {

// Nearest-neighbour alone let two vertices claim one partner where a face's asymmetry is as
// large as its vertex spacing (lids and lips); a uniform grid finds each vertex's few nearest.
std::vector<int> nearest_mirror_map(const std::vector<Vec3>& V) {
  const double cell = 4.0;
  std::unordered_map<int64_t, std::vector<int>> grid;
  for (size_t v = 0; v < V.size(); ++v) grid[grid_key(V[v], cell)].push_back(static_cast<int>(v));
  const int n = static_cast<int>(V.size());
  std::vector<int> nearest(n, -1);
  std::vector<std::tuple<double, int, int>> pairs;  // distance^2, v, u
  constexpr size_t kCandidates = 12;                // per vertex, its nearest few
  std::vector<std::pair<double, int>> near;
  for (int v = 0; v < n; ++v) {
    const Vec3 q = reflected(V[v]);
    near.clear();
    for (int r = 1; near.empty(); ++r)  // widen until something is found
      for (int dx = -r; dx <= r; ++dx)
        for (int dy = -r; dy <= r; ++dy)
          for (int dz = -r; dz <= r; ++dz) {
            auto it = grid.find(grid_key(q, cell, dx, dy, dz));
            if (it == grid.end()) continue;
            for (int u : it->second) near.emplace_back((V[u] - q).squaredNorm(), u);
          }
    const size_t k = std::min(kCandidates, near.size());
    std::partial_sort(near.begin(), near.begin() + k, near.end());
    nearest[v] = near[0].second;
    for (size_t i = 0; i < k; ++i)
      pairs.emplace_back(near[i].first, std::min(v, near[i].second), std::max(v, near[i].second));
  }
  // (v, u) and (u, v) measure the same pair: |V_u - M V_v| = |V_v - M V_u|; a pair found from
  // both ends is listed twice, harmlessly.
  std::sort(pairs.begin(), pairs.end());
  std::vector<int> m(n, -1);
  for (const auto& [d, v, u] : pairs)
    if (m[v] < 0 && m[u] < 0) m[v] = u, m[u] = v;
  // A vertex whose partner a closer pair took (the crop and the cavities' removal are not exactly
  // symmetric, so a few have none) takes its nearest, one way.
  for (int v = 0; v < n; ++v)
    if (m[v] < 0) m[v] = nearest[v];
  return m;
}

// Catmull-Clark keeps an exact symmetry, so the base positions subdivided as the face is are
// paired by position.
std::vector<int> exact_mirror_map(const CharacterRig& rig, const Subdivision& sub, size_t coarse_vertices) {
  if (rig.empty() || rig.face_body.size() != coarse_vertices) return {};
  std::vector<Vec3> base(coarse_vertices);
  for (size_t v = 0; v < coarse_vertices; ++v) {
    const int b = rig.face_body[v];
    if (b < 0 || size_t(b) >= rig.body.size()) return {};
    base[v] = rig.body[b];
  }
  const std::vector<Vec3> X = subdivide_positions(sub, base);
  const double cell = 0.5, tolerance = 0.01;
  std::unordered_map<int64_t, std::vector<int>> grid;
  for (size_t v = 0; v < X.size(); ++v) grid[grid_key(X[v], cell)].push_back(int(v));
  std::vector<int> m(X.size(), -1);
  for (size_t v = 0; v < X.size(); ++v) {
    const Vec3 q = reflected(X[v]);
    for (int dx = -1; dx <= 1 && m[v] < 0; ++dx)
      for (int dy = -1; dy <= 1 && m[v] < 0; ++dy)
        for (int dz = -1; dz <= 1 && m[v] < 0; ++dz) {
          auto it = grid.find(grid_key(q, cell, dx, dy, dz));
          if (it == grid.end()) continue;
          for (int u : it->second)
            if ((X[u] - q).norm() < tolerance) m[v] = u;
        }
    if (m[v] < 0) return {};
  }
  for (size_t v = 0; v < X.size(); ++v)
    if (m[m[v]] != int(v)) return {};
  return m;
}

std::vector<SurfacePoint> surface_mirror_map(const std::vector<Vec3>& V, const std::vector<Triangle>& T) {
  const TriangleBvh bvh(V, T);
  std::vector<SurfacePoint> map(V.size());
  for (size_t v = 0; v < V.size(); ++v) {
    const ClosestPoint c = bvh.closest(reflected(V[v]));
    map[v] = {c.triangle, c.barycentric};
  }
  return map;
}

std::vector<Vec3> mirrored(const std::vector<Vec3>& P, const std::vector<int>& map) {
  std::vector<Vec3> out(map.size());
  for (size_t v = 0; v < map.size(); ++v) out[v] = reflected(P[map[v]]);
  return out;
}

std::vector<Vec3> mirrored(const std::vector<Vec3>& P, const std::vector<SurfacePoint>& map,
                           const std::vector<Triangle>& T) {
  std::vector<Vec3> out(map.size());
  for (size_t v = 0; v < map.size(); ++v) {
    const Triangle& t = T[map[v].triangle];
    const Vec3& b = map[v].barycentric;
    out[v] = reflected(b[0] * P[t.a] + b[1] * P[t.b] + b[2] * P[t.c]);
  }
  return out;
}

}  // namespace facesculpt
