// The region of influence of a direct edit (docs/design.md#region, paper §4.1): free (or
// fully edited) within `inner` mm of `center`, a smoothstep falloff to `outer`, and beyond it
// a random fraction of the vertices held where they are.
#pragma once

#include <cstdint>
#include <vector>

#include "solver/solver.h"

namespace facesculpt {

struct Region {
  Vec3 center = Vec3::Zero();
  double inner = 15, outer = 40;
};

// 1 within inner, 0 beyond outer, smoothstep s^2 (3 - 2 s) between, s = (outer - d) / (outer - inner).
double region_weight(const Region& r, const Vec3& x);

// Position targets of a drag of `vertex` to `target` on face X (#V by 3): first the vertex
// itself (weight 1), then every vertex between inner and outer held where it is with weight
// 1 - region_weight, then a random `hold_fraction` of those beyond outer with weight 1. The
// random set depends only on `seed` (one draw per vertex, inside or not).
std::vector<PositionTarget> drag_targets(const std::vector<Vec3>& X, int vertex, const Vec3& target, double inner,
                                         double outer, double hold_fraction, uint64_t seed);

// The holds of a symmetric drag (docs/design.md#symmetry): one region pair about X[a] and X[b]
// (b = mirror[a]), built together, so that neither region's holds fall in the other's free
// zone. With d = the distance to the nearer centre: free for d <= inner; held where it is with
// weight 1 - max(w_a, w_b) (= the single region's 1 - w at d) for d < outer; beyond both outer
// radii held with probability hold_fraction, from one draw per vertex from `seed` as in
// drag_targets, vertex v deciding by the draw of min(v, mirror[v]): a mirror pair is held or
// free together, and the set is the same whichever of a, b was clicked. Neither a nor b is a
// hold; the handles are the caller's.
std::vector<PositionTarget> pair_drag_holds(const std::vector<Vec3>& X, int a, int b, const std::vector<int>& mirror,
                                            double inner, double outer, double hold_fraction, uint64_t seed);

}  // namespace facesculpt
