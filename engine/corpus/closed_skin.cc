#include "corpus/closed_skin.h"

namespace facesculpt {
namespace {

std::vector<Triangle> closed_triangles(const std::vector<Vec3>& skin, const std::vector<std::vector<int>>& F) {
  std::vector<Triangle> T = triangulate(F);
  for (const auto& loop : boundary_loops(F)) {
    // Close each opening by zipping its two halves together, split at its leftmost and
    // rightmost vertices: closed lips, closed lids, a flat seal across the neck. (A fan about
    // the centroid would put the seal behind the lips, in front of the teeth.)
    const int n = static_cast<int>(loop.size());
    if (n < 3) continue;
    int lo = 0, hi = 0;
    for (int k = 0; k < n; ++k) {
      if (skin[loop[k]].x() < skin[loop[lo]].x()) lo = k;
      if (skin[loop[k]].x() > skin[loop[hi]].x()) hi = k;
    }
    std::vector<int> a, b;  // a: lo -> hi along the loop, b: lo -> hi the other way round
    for (int k = lo;; k = (k + 1) % n) {
      a.push_back(loop[k]);
      if (k == hi) break;
    }
    for (int k = lo;; k = (k + n - 1) % n) {
      b.push_back(loop[k]);
      if (k == hi) break;
    }
    size_t i = 0, j = 0;
    while (i + 1 < a.size() || j + 1 < b.size()) {
      // Advance along the chain whose next step is relatively shorter.
      bool step_a = j + 1 >= b.size() || (i + 1 < a.size() && double(i + 1) / a.size() <= double(j + 1) / b.size());
      if (step_a) {
        T.push_back({a[i], a[i + 1], b[j]});
        ++i;
      } else {
        T.push_back({a[i], b[j + 1], b[j]});
        ++j;
      }
    }
  }
  return T;
}

}  // namespace

ClosedSkin::ClosedSkin(const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F)
    : bvh_(V, closed_triangles(V, F)) {}

bool ClosedSkin::inside(const Vec3& p) const {
  static const Vec3 dirs[3] = {Vec3(0.5377, 0.8031, 0.2567).normalized(), Vec3(-0.6121, 0.2207, 0.7594).normalized(),
                               Vec3(0.1893, -0.7431, -0.6418).normalized()};
  int odd = 0;
  for (const Vec3& d : dirs) odd += bvh_.crossings(p, d) % 2;
  return odd >= 2;
}

double ClosedSkin::signed_depth(const Vec3& p, Vec3* outward) const {
  ClosestPoint c = bvh_.closest(p);
  bool in = inside(p);
  if (outward) {
    Vec3 d = c.point - p;
    double n = d.norm();
    *outward = n > 1e-12 ? Vec3((in ? d : -d) / n) : Vec3::UnitZ();
  }
  return in ? c.distance : -c.distance;
}

}  // namespace facesculpt
