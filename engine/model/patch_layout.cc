#include "model/patch_layout.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <set>

namespace facesculpt {
namespace {

using Graph = std::vector<std::vector<std::pair<int, double>>>;

// Edge lengths are half geometric (relative to the mean edge) and half one hop: pure
// geometry would give the dense face tiny-count patches and the coarse scalp patches of one
// or two vertices; pure hops would ignore the shape. A typical edge weighs 1.
Graph edge_graph(const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F) {
  std::vector<std::set<int>> nb(V.size());
  for (const auto& f : F)
    for (size_t k = 0; k < f.size(); ++k) {
      int a = f[k], b = f[(k + 1) % f.size()];
      nb[a].insert(b);
      nb[b].insert(a);
    }
  double total = 0;
  size_t count = 0;
  for (size_t v = 0; v < V.size(); ++v)
    for (int u : nb[v]) {
      total += (V[v] - V[u]).norm();
      ++count;
    }
  const double mean = count ? total / count : 1.0;
  Graph g(V.size());
  for (size_t v = 0; v < V.size(); ++v)
    for (int u : nb[v]) g[v].push_back({u, 0.5 * (V[v] - V[u]).norm() / mean + 0.5});
  return g;
}

// Dijkstra from `sources` (distance 0), lowering `dist` where it finds shorter paths and
// writing the source's label; stops beyond `limit`.
void dijkstra(const Graph& g, const std::vector<int>& sources, const std::vector<int>& labels,
              std::vector<double>* dist, std::vector<int>* label, double limit) {
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> q;
  for (size_t i = 0; i < sources.size(); ++i) {
    (*dist)[sources[i]] = 0;
    if (label) (*label)[sources[i]] = labels[i];
    q.push({0, sources[i]});
  }
  while (!q.empty()) {
    auto [d, v] = q.top();
    q.pop();
    if (d > (*dist)[v]) continue;
    for (auto [u, w] : g[v]) {
      double nd = d + w;
      if (nd < (*dist)[u] && nd <= limit) {
        (*dist)[u] = nd;
        if (label) (*label)[u] = (*label)[v];
        q.push({nd, u});
      }
    }
  }
}

}  // namespace

PatchLayout layout_patches(const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F, int K, double band,
                           uint64_t seed) {
  const int n = static_cast<int>(V.size());
  const double inf = std::numeric_limits<double>::infinity();
  Graph g = edge_graph(V, F);
  PatchLayout L;
  // Farthest-point seeds: each new seed is the vertex geodesically farthest from all seeds so
  // far (ties to the lower index, so the layout depends only on the mesh and `seed`).
  std::vector<double> dist(n, inf);
  std::vector<int> label(n, -1);
  int s = static_cast<int>(seed % static_cast<uint64_t>(n));
  for (int k = 0; k < K; ++k) {
    L.seeds.push_back(s);
    dijkstra(g, {s}, {k}, &dist, &label, inf);
    s = static_cast<int>(std::max_element(dist.begin(), dist.end(), [](double a, double b) {
                           return (std::isinf(a) ? -1 : a) < (std::isinf(b) ? -1 : b);
                         }) - dist.begin());
  }
  L.core = label;
  // Vertices the seeds never reached (separate pieces) join the nearest seed in space.
  for (int v = 0; v < n; ++v)
    if (L.core[v] < 0) {
      int best = 0;
      for (int k = 1; k < K; ++k)
        if ((V[L.seeds[k]] - V[v]).squaredNorm() < (V[L.seeds[best]] - V[v]).squaredNorm()) best = k;
      L.core[v] = best;
    }
  double mean_radius = 0;
  std::vector<std::vector<int>> cores(K);
  for (int v = 0; v < n; ++v) cores[L.core[v]].push_back(v);
  for (int k = 0; k < K; ++k) {
    double r = 0;
    for (int v : cores[k]) r = std::max(r, dist[v]);
    mean_radius += r / K;
  }
  // At least 1.5 typical edges, so every patch reaches past its core into its neighbours.
  const double width = std::max(band * mean_radius, 1.5);
  L.vertices.resize(K);
  L.weight.resize(K);
  std::vector<std::vector<std::pair<int, double>>> raw(n);  // vertex -> (patch, raw weight)
  std::vector<double> d(n, inf);
  for (int k = 0; k < K; ++k) {
    // Grow the core by `width` (geodesic); weight 1 in the core, falling smoothly to 0 at the
    // band's edge: w = (1 - t^2)^2, t = distance / width.
    dijkstra(g, cores[k], std::vector<int>(cores[k].size(), k), &d, nullptr, width);
    for (int v = 0; v < n; ++v) {
      if (std::isinf(d[v])) continue;
      double t = d[v] / width;
      double w = t >= 1 ? 0 : (1 - t * t) * (1 - t * t);
      if (w > 1e-6) raw[v].push_back({k, w});
      d[v] = inf;
    }
  }
  for (int v = 0; v < n; ++v) {
    double sum = 0;
    for (auto [k, w] : raw[v]) sum += w;
    for (auto [k, w] : raw[v]) {
      L.vertices[k].push_back(v);
      L.weight[k].push_back(w / sum);
    }
  }
  L.neighbours.resize(K);
  for (int v = 0; v < n; ++v)
    for (auto [a, wa] : raw[v])
      for (auto [b, wb] : raw[v])
        if (a != b) L.neighbours[a].push_back(b);
  for (auto& nb : L.neighbours) {
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
  }
  return L;
}

}  // namespace facesculpt
