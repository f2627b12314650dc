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

PatchLayout layout_patches(const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F,
                           const LayoutOptions& options) {
  const int n = static_cast<int>(V.size());
  const int K = options.patches;
  const std::vector<int>& mirror = options.mirror;
  const double inf = std::numeric_limits<double>::infinity();
  const bool symmetric = mirror.size() == V.size();
  Graph g = edge_graph(V, F);
  PatchLayout L;
  // Farthest-point seeds: each new seed is the vertex geodesically farthest from all seeds so
  // far (ties to the lower index, so the layout depends only on the mesh and `seed`). A
  // symmetric layout adds each seed's mirror with it, and fills a last odd place on the midline.
  std::vector<double> dist(n, inf);
  std::vector<int> label(n, -1);
  auto farthest = [&](bool midline_only) {
    int best = -1;
    for (int v = 0; v < n; ++v) {
      if (midline_only && mirror[v] != v) continue;
      const double d = std::isinf(dist[v]) ? -1 : dist[v];
      if (best < 0 || d > (std::isinf(dist[best]) ? -1 : dist[best])) best = v;
    }
    return best;
  };
  int s = static_cast<int>(options.seed % static_cast<uint64_t>(n));
  while (static_cast<int>(L.seeds.size()) < K) {
    const int k = static_cast<int>(L.seeds.size());
    if (symmetric && mirror[s] != s && k + 2 > K) {
      const int m = farthest(true);
      if (m >= 0) s = m;  // else: no midline vertex, the last seed stands alone
    }
    L.seeds.push_back(s);
    if (symmetric) L.partner.push_back(k);
    dijkstra(g, {s}, {k}, &dist, &label, inf);
    if (symmetric && mirror[s] != s && k + 2 <= K) {
      L.seeds.push_back(mirror[s]);
      L.partner.back() = k + 1;
      L.partner.push_back(k);
      dijkstra(g, {mirror[s]}, {k + 1}, &dist, &label, inf);
    }
    s = farthest(false);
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
  // Each patch's band: the layout's, or the first wider region's that holds its core's centroid;
  // at least 1.5 typical edges, so every patch reaches past its core into its neighbours.
  auto band_width = [&](const std::vector<int>& core) {
    Vec3 c = Vec3::Zero();
    for (int v : core) c += V[v] / static_cast<double>(core.size());
    double band = options.band;
    for (const BandRegion& r : options.regions)
      if ((c - r.centre).norm() <= r.radius) {
        band = r.band;
        break;
      }
    return std::max(band * mean_radius, 1.5);
  };
  L.vertices.resize(K);
  L.weight.resize(K);
  std::vector<std::vector<std::pair<int, double>>> raw(n);  // vertex -> (patch, raw weight)
  std::vector<double> d(n, inf);
  for (int k = 0; k < K; ++k) {
    // Grow the core by `width` (geodesic); weight 1 in the core, falling smoothly to 0 at the
    // band's edge: w = (1 - t^2)^2, t = distance / width.
    const double width = band_width(cores[k]);
    dijkstra(g, cores[k], std::vector<int>(cores[k].size(), k), &d, nullptr, width);
    for (int v = 0; v < n; ++v) {
      if (std::isinf(d[v])) continue;
      double t = d[v] / width;
      double w = t >= 1 ? 0 : (1 - t * t) * (1 - t * t);
      if (w > 1e-6) raw[v].push_back({k, w});
      d[v] = inf;
    }
  }
  if (symmetric) {
    // w(v, k) = (w(v, k) + w(mirror v, partner k)) / 2: each patch the mirror image of its
    // partner, whatever ties the geodesics broke one way on one side and the other on the other.
    std::vector<std::vector<std::pair<int, double>>> sym(n);
    for (int v = 0; v < n; ++v) {
      std::vector<std::pair<int, double>>& out = sym[v];
      for (auto [k, w] : raw[v]) out.push_back({k, 0.5 * w});
      for (auto [k, w] : raw[mirror[v]]) out.push_back({L.partner[k], 0.5 * w});
      std::sort(out.begin(), out.end());
      size_t j = 0;
      for (size_t i = 0; i < out.size(); ++i)
        if (j > 0 && out[j - 1].first == out[i].first) out[j - 1].second += out[i].second;
        else out[j++] = out[i];
      out.resize(j);
    }
    raw = std::move(sym);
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
