#include "editor/region.h"

#include <random>

namespace facesculpt {

double region_weight(const Region& r, const Vec3& x) {
  const double d = (x - r.center).norm();
  if (d <= r.inner) return 1;
  if (d >= r.outer) return 0;
  const double s = (r.outer - d) / (r.outer - r.inner);
  return s * s * (3 - 2 * s);
}

std::vector<PositionTarget> drag_targets(const std::vector<Vec3>& X, int vertex, const Vec3& target, double inner,
                                         double outer, double hold_fraction, uint64_t seed) {
  std::vector<PositionTarget> t{{vertex, target, 1.0}};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  for (size_t v = 0; v < X.size(); ++v) {
    if (static_cast<int>(v) == vertex) continue;
    const double r = (X[v] - X[vertex]).norm();
    const double pick = u(rng);  // drawn for every vertex, so the set depends only on the seed
    if (r <= inner) continue;
    if (r < outer) {
      const double s = (r - inner) / (outer - inner);
      t.push_back({static_cast<int>(v), X[v], s * s * (3 - 2 * s)});
    } else if (pick < hold_fraction) {
      t.push_back({static_cast<int>(v), X[v], 1.0});
    }
  }
  return t;
}

std::vector<PositionTarget> pair_drag_holds(const std::vector<Vec3>& X, int a, int b, const std::vector<int>& mirror,
                                            double inner, double outer, double hold_fraction, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> pick(X.size());
  for (double& p : pick) p = u(rng);  // one draw per vertex, in order: the set depends only on the seed
  std::vector<PositionTarget> t;
  for (size_t v = 0; v < X.size(); ++v) {
    const int i = static_cast<int>(v);
    if (i == a || i == b) continue;
    // Equal radii: the nearer centre has the larger weight, so 1 - max(w_a, w_b) is the single
    // region's falloff at the nearer distance (and symmetric in a, b bit for bit).
    const double r = std::min((X[v] - X[a]).norm(), (X[v] - X[b]).norm());
    if (r <= inner) continue;
    if (r < outer) {
      const double s = (r - inner) / (outer - inner);
      t.push_back({i, X[v], s * s * (3 - 2 * s)});
    } else if (pick[mirror.empty() ? v : std::min<size_t>(v, mirror[v])] < hold_fraction) {
      t.push_back({i, X[v], 1.0});
    }
  }
  return t;
}

}  // namespace facesculpt
