#include "corpus/fold_relaxation.h"

#include <algorithm>
#include <utility>

#include "mesh_folds.h"

namespace facesculpt {
namespace {

// What "bad" means for one triangle of a shape X of the reference's topology.
class FoldTest {
 public:
  FoldTest(const std::vector<Triangle>& T, const std::vector<Vec3>& base, const FoldRelaxationOptions& options)
      : T_(T),
        base_(base),
        min_cos_(options.min_cos),
        neighbours_(triangle_neighbours(T)),
        folded_on_base_(folded_triangles(T, neighbours_, base)) {}

  const std::vector<std::vector<int>>& neighbours() const { return neighbours_; }

  // Turned against the reference by more than acos(min_cos), or folded back onto its neighbours
  // (unless it is on the reference already: a fold-free shape may not be reachable there).
  bool bad(const std::vector<Vec3>& X, int t) const {
    const Vec3 n = area_normal(X, T_[t]), m = area_normal(base_, T_[t]);
    if (n.dot(m) <= min_cos_ * n.norm() * m.norm()) return true;
    return !folded_on_base_[t] && !neighbours_[t].empty() && n.dot(around_of(X, t)) <= 0;
  }

  std::vector<char> all_bad(const std::vector<Vec3>& X) const {
    std::vector<char> out(T_.size());
    for (size_t t = 0; t < T_.size(); ++t) out[t] = bad(X, int(t));
    return out;
  }

 private:
  Vec3 around_of(const std::vector<Vec3>& X, int t) const {
    Vec3 sum = Vec3::Zero();
    for (int u : neighbours_[t]) sum += area_normal(X, T_[u]);
    return sum;
  }

  const std::vector<Triangle>& T_;
  const std::vector<Vec3>& base_;
  double min_cos_;
  std::vector<std::vector<int>> neighbours_;
  std::vector<char> folded_on_base_;
};

std::vector<std::vector<int>> vertex_neighbours(const std::vector<Triangle>& T, size_t nv) {
  std::vector<std::vector<int>> out(nv);
  for (const Triangle& t : T)
    for (auto [a, b] : {std::pair{t.a, t.b}, std::pair{t.b, t.c}, std::pair{t.c, t.a}}) {
      out[a].push_back(b);
      out[b].push_back(a);
    }
  for (auto& a : out) {
    std::sort(a.begin(), a.end());
    a.erase(std::unique(a.begin(), a.end()), a.end());
  }
  return out;
}

// Connected regions (over `adjacent`) of the vertices where X differs from drawn: #V region
// indices, -1 where unmoved; their count in *regions.
std::vector<int> moved_regions(const std::vector<std::vector<int>>& adjacent, const std::vector<Vec3>& drawn,
                               const std::vector<Vec3>& X, int* regions) {
  std::vector<int> region(X.size(), -1);
  *regions = 0;
  for (size_t v = 0; v < X.size(); ++v) {
    if (region[v] >= 0 || X[v] == drawn[v]) continue;
    std::vector<int> stack{int(v)};
    region[v] = *regions;
    while (!stack.empty()) {
      const int u = stack.back();
      stack.pop_back();
      for (int w : adjacent[u])
        if (region[w] < 0 && X[w] != drawn[w]) region[w] = *regions, stack.push_back(w);
    }
    ++*regions;
  }
  return region;
}

// The relaxed shape is fold-free but smoother than it needs to be: each region of moved
// vertices goes back towards the drawn shape, X = drawn + t (relaxed - drawn), with the least t
// in {1/64, ..., 1} that leaves none of the triangles its vertices touch (and their edge
// neighbours, whose fold test reads them) bad.
void blend_back(const std::vector<Triangle>& T, const FoldTest& test, const std::vector<std::vector<int>>& adjacent,
                const std::vector<Vec3>& drawn, std::vector<Vec3>* X) {
  const std::vector<Vec3> relaxed = *X;
  int regions = 0;
  const std::vector<int> region = moved_regions(adjacent, drawn, relaxed, &regions);
  std::vector<std::vector<int>> vertices(regions), check(regions);
  for (size_t v = 0; v < X->size(); ++v)
    if (region[v] >= 0) vertices[region[v]].push_back(int(v));
  for (size_t t = 0; t < T.size(); ++t)
    for (int v : {T[t].a, T[t].b, T[t].c})
      if (region[v] >= 0) {
        check[region[v]].push_back(int(t));
        for (int u : test.neighbours()[t]) check[region[v]].push_back(u);
        break;
      }
  for (int r = 0; r < regions; ++r) {
    std::sort(check[r].begin(), check[r].end());
    check[r].erase(std::unique(check[r].begin(), check[r].end()), check[r].end());
    auto fine = [&](double t) {
      for (int v : vertices[r]) (*X)[v] = drawn[v] + t * (relaxed[v] - drawn[v]);
      return std::none_of(check[r].begin(), check[r].end(), [&](int k) { return test.bad(*X, k); });
    };
    int step = 1;
    while (step < 64 && !fine(step / 64.0)) ++step;
    fine(step / 64.0);
  }
}

}  // namespace

FoldRelaxation relax_folds(const std::vector<Triangle>& T, const std::vector<Vec3>& base, std::vector<Vec3>* X,
                           const FoldRelaxationOptions& options) {
  FoldRelaxation out;
  const size_t nv = base.size();
  const FoldTest test(T, base, options);
  const std::vector<std::vector<int>> adjacent = vertex_neighbours(T, nv);
  const std::vector<Vec3> drawn = *X;
  std::vector<Vec3> d(nv);
  for (size_t v = 0; v < nv; ++v) d[v] = (*X)[v] - base[v];
  std::vector<char> bad = test.all_bad(*X);
  out.bad_before = int(std::count(bad.begin(), bad.end(), 1));
  int rings = options.rings;
  while (std::count(bad.begin(), bad.end(), 1) > 0 && out.rounds < options.max_rounds) {
    ++out.rounds;
    if (out.rounds % 10 == 0) ++rings;
    // The region: the bad triangles' vertices grown by `rings` rings.
    std::vector<char> in(nv, 0);
    std::vector<int> front;
    for (size_t t = 0; t < T.size(); ++t)
      if (bad[t])
        for (int v : {T[t].a, T[t].b, T[t].c})
          if (!in[v]) in[v] = 1, front.push_back(v);
    for (int r = 0; r < rings; ++r) {
      std::vector<int> next;
      for (int v : front)
        for (int u : adjacent[v])
          if (!in[u]) in[u] = 1, next.push_back(u);
      front = std::move(next);
    }
    for (int s = 0; s < options.sweeps; ++s) {
      std::vector<Vec3> next = d;
      for (size_t v = 0; v < nv; ++v) {
        if (!in[v] || adjacent[v].empty()) continue;
        Vec3 sum = Vec3::Zero();
        for (int u : adjacent[v]) sum += d[u];
        next[v] = sum / double(adjacent[v].size());
      }
      d = std::move(next);
    }
    for (size_t v = 0; v < nv; ++v) (*X)[v] = base[v] + d[v];
    bad = test.all_bad(*X);
  }
  out.bad_after = int(std::count(bad.begin(), bad.end(), 1));
  if (out.bad_after == 0 && out.rounds > 0) blend_back(T, test, adjacent, drawn, X);
  for (size_t v = 0; v < nv; ++v) {
    const double move = ((*X)[v] - drawn[v]).norm();
    if (move > 0) ++out.vertices_moved;
    out.largest_move_mm = std::max(out.largest_move_mm, move);
  }
  return out;
}

}  // namespace facesculpt
