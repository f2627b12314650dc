#include "model/anatomy_sites.h"

#include <algorithm>
#include <functional>
#include <limits>
#include <queue>
#include <utility>

namespace facesculpt {

std::vector<int> farthest_point_sites(const std::vector<Vec3>& V, const std::vector<int>& candidates, size_t count) {
  std::vector<int> sites;
  if (candidates.empty()) return sites;
  count = std::min(count, candidates.size());
  // d2[i]: squared distance from candidate i to the nearest site so far.
  std::vector<double> d2(candidates.size(), std::numeric_limits<double>::infinity());
  size_t pick = 0;
  for (size_t k = 0; k < count; ++k) {
    sites.push_back(candidates[pick]);
    const Vec3 p = V[candidates[pick]];
    size_t far = 0;
    for (size_t i = 0; i < candidates.size(); ++i) {
      d2[i] = std::min(d2[i], (V[candidates[i]] - p).squaredNorm());
      if (d2[i] > d2[far]) far = i;
    }
    pick = far;
  }
  std::sort(sites.begin(), sites.end());
  return sites;
}

std::vector<double> site_areas(const std::vector<Vec3>& V, const std::vector<Triangle>& T,
                               const std::vector<char>& covered, const std::vector<int>& sites) {
  const size_t nv = V.size();
  // Edges between covered vertices only: a cell does not leak across skin that is not sampled
  // (the nose's cartilage, the lips over the teeth).
  std::vector<std::vector<int>> next(nv);
  for (const Triangle& t : T)
    for (auto [a, b] : {std::pair{t.a, t.b}, std::pair{t.b, t.c}, std::pair{t.c, t.a}})
      if (covered[a] && covered[b]) next[a].push_back(b), next[b].push_back(a);
  std::vector<double> dist(nv, std::numeric_limits<double>::infinity());
  std::vector<int> owner(nv, -1);
  using Item = std::pair<double, int>;  // (distance, vertex)
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (size_t s = 0; s < sites.size(); ++s) {
    dist[sites[s]] = 0;
    owner[sites[s]] = static_cast<int>(s);
    queue.push({0.0, sites[s]});
  }
  while (!queue.empty()) {
    auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;
    for (int u : next[v]) {
      const double du = d + (V[u] - V[v]).norm();
      // Ties go to the lower site so that the cells do not depend on the queue's order.
      if (du < dist[u] || (du == dist[u] && owner[v] < owner[u])) {
        dist[u] = du;
        owner[u] = owner[v];
        queue.push({du, u});
      }
    }
  }
  const std::vector<double> area = vertex_areas(V, T);
  std::vector<double> out(sites.size(), 0.0);
  for (size_t v = 0; v < nv; ++v)
    if (owner[v] >= 0) out[owner[v]] += area[v];
  return out;
}

}  // namespace facesculpt
