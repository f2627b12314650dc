#include "mesh.h"

#include <algorithm>
#include <limits>
#include <map>
#include <numeric>

namespace facesculpt {

std::vector<Triangle> triangulate(const std::vector<std::vector<int>>& F) {
  std::vector<Triangle> T;
  T.reserve(F.size() * 2);
  for (const auto& f : F)
    for (size_t k = 1; k + 1 < f.size(); ++k) T.push_back({f[0], f[k], f[k + 1]});
  return T;
}

std::vector<Vec3> vertex_normals(const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F) {
  std::vector<Vec3> N(V.size(), Vec3::Zero());
  for (const Triangle& t : triangulate(F)) {
    // Cross product length = 2 * area, so this weights by area.
    Vec3 n = (V[t.b] - V[t.a]).cross(V[t.c] - V[t.a]);
    N[t.a] += n;
    N[t.b] += n;
    N[t.c] += n;
  }
  for (Vec3& n : N) {
    double l = n.norm();
    if (l > 0) n /= l;
  }
  return N;
}

std::vector<double> vertex_areas(const std::vector<Vec3>& V, const std::vector<Triangle>& T) {
  std::vector<double> A(V.size(), 0.0);
  for (const Triangle& t : T) {
    const double third = (V[t.b] - V[t.a]).cross(V[t.c] - V[t.a]).norm() / 6;  // area / 3
    A[t.a] += third;
    A[t.b] += third;
    A[t.c] += third;
  }
  return A;
}

Mesh submesh(const Mesh& m, const std::vector<int>& keep_vertices, std::vector<int>* remap_out) {
  std::vector<int> remap(m.V.size(), -1);
  std::vector<int> keep = keep_vertices;
  std::sort(keep.begin(), keep.end());
  keep.erase(std::unique(keep.begin(), keep.end()), keep.end());
  Mesh out;
  for (int v : keep) {
    remap[v] = static_cast<int>(out.V.size());
    out.V.push_back(m.V[v]);
  }
  for (const auto& f : m.F) {
    std::vector<int> g;
    g.reserve(f.size());
    for (int v : f) {
      if (remap[v] < 0) break;
      g.push_back(remap[v]);
    }
    if (g.size() == f.size()) out.F.push_back(std::move(g));
  }
  if (remap_out) *remap_out = std::move(remap);
  return out;
}

std::vector<int> largest_component(const Mesh& m) {
  std::vector<int> parent(m.V.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& f : m.F)
    for (size_t k = 1; k < f.size(); ++k) parent[find(f[k])] = find(f[0]);
  std::vector<int> used(m.V.size(), 0), size(m.V.size(), 0);
  for (const auto& f : m.F)
    for (int v : f) used[v] = 1;
  for (size_t v = 0; v < m.V.size(); ++v)
    if (used[v]) ++size[find(static_cast<int>(v))];
  int best = static_cast<int>(std::max_element(size.begin(), size.end()) - size.begin());
  std::vector<int> out;
  for (size_t v = 0; v < m.V.size(); ++v)
    if (used[v] && find(static_cast<int>(v)) == best) out.push_back(static_cast<int>(v));
  return out;
}

std::vector<std::vector<int>> boundary_loops(const std::vector<std::vector<int>>& F) {
  // A directed edge whose reverse is absent lies on the boundary.
  std::map<std::pair<int, int>, int> count;
  for (const auto& f : F)
    for (size_t k = 0; k < f.size(); ++k) count[{f[k], f[(k + 1) % f.size()]}]++;
  std::multimap<int, int> next;
  for (const auto& [e, n] : count)
    if (!count.count({e.second, e.first})) next.insert({e.first, e.second});
  std::vector<std::vector<int>> loops;
  while (!next.empty()) {
    auto it = next.begin();
    int start = it->first;
    std::vector<int> loop{start};
    int cur = it->second;
    next.erase(it);
    while (cur != start) {
      loop.push_back(cur);
      auto nx = next.find(cur);
      if (nx == next.end()) break;  // open chain on a non-manifold boundary
      cur = nx->second;
      next.erase(nx);
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

uint64_t topology_hash(int vertex_count, const std::vector<std::vector<int>>& F) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](uint64_t x) {
    for (int b = 0; b < 8; ++b) {
      h ^= (x >> (8 * b)) & 0xff;
      h *= 1099511628211ull;
    }
  };
  mix(static_cast<uint64_t>(vertex_count));
  for (const auto& f : F) {
    mix(f.size());
    for (int v : f) mix(static_cast<uint64_t>(v));
  }
  return h;
}

void bounds(const std::vector<Vec3>& V, Vec3* lo, Vec3* hi) {
  *lo = Vec3::Constant(std::numeric_limits<double>::max());
  *hi = -*lo;
  for (const Vec3& v : V) {
    *lo = lo->cwiseMin(v);
    *hi = hi->cwiseMax(v);
  }
}

std::vector<std::vector<int>> opening_loops(const std::vector<Vec3>& V, const std::vector<std::vector<int>>& faces) {
  auto loops = boundary_loops(faces);
  auto mean_y = [&](const std::vector<int>& l) {
    double y = 0;
    for (int v : l) y += V[v].y() / l.size();
    return y;
  };
  if (loops.empty()) return loops;
  loops.erase(std::min_element(loops.begin(), loops.end(),
                               [&](const auto& a, const auto& b) { return mean_y(a) < mean_y(b); }));
  return loops;
}

}  // namespace facesculpt
