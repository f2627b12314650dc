// The parts of a head that are not skin and not bone: the eyes, the teeth and the tongue
// (MakeHuman's helper geometry, docs/design.md#helpers). They are rigid; a sculpted face
// carries each by a similarity fit: to the skin vertices about it, to the skull or to the jaw.
#pragma once

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <string>
#include <vector>

#include "mesh.h"

namespace facesculpt {

using Vec2 = Eigen::Vector2d;

struct HelperMesh {
  std::string name;                 // eye_l, eye_r, teeth_upper, teeth_lower, tongue
  std::vector<Vec3> V;              // #H rest positions (mm, head frame, at the mean face)
  std::vector<std::vector<int>> F;  // polygons over V
  std::vector<Vec2> uv;             // #H texture coordinates (MakeHuman's layout), or empty
  int bone = 0;                     // what carries it: kFollowsSkin, kFollowsJaw or kFollowsSkull
  std::vector<int> anchors;         // face vertices of the skin fit, ascending (set by the model)
};

// What carries a helper (HelperMesh::bone): the eyes the lids about them; the lower teeth and
// tongue the jaw; the upper teeth the skull, whose maxilla holds them (the lips about them
// include the lower lip, which opens with the jaw).
inline constexpr int kFollowsSkin = 0, kFollowsJaw = 1, kFollowsSkull = 2;

// How many skin vertices carry a helper: enough that a fit is not swayed by one vertex, few
// enough that they stay the eyelids about an eye, the lips in front of the teeth.
inline constexpr int kHelperAnchorCount = 24;

// The `k` vertices among the first `count` of `skin` nearest to the helper (distance to its
// nearest vertex), ascending by index: the skin whose motion the helper follows.
inline std::vector<int> nearest_skin_vertices(const std::vector<Vec3>& skin, int count, const std::vector<Vec3>& helper,
                                              int k) {
  std::vector<std::pair<double, int>> d;
  d.reserve(count);
  for (int v = 0; v < count; ++v) {
    double best = 1e300;
    for (const Vec3& h : helper) best = std::min(best, (skin[v] - h).squaredNorm());
    d.push_back({best, v});
  }
  k = std::min<int>(k, static_cast<int>(d.size()));
  std::partial_sort(d.begin(), d.begin() + k, d.end());
  std::vector<int> out;
  for (int i = 0; i < k; ++i) out.push_back(d[i].second);
  std::sort(out.begin(), out.end());
  return out;
}

// The similarity (rotation, uniform scale, translation) that best maps P onto Q, same
// ordering (Umeyama): a rigid part follows the skin or bone about it, growing with the head.
inline Eigen::Affine3d similarity_fit(const std::vector<Vec3>& P, const std::vector<Vec3>& Q) {
  Eigen::Matrix3Xd A(3, P.size()), B(3, Q.size());
  for (size_t i = 0; i < P.size(); ++i) {
    A.col(i) = P[i];
    B.col(i) = Q[i];
  }
  return Eigen::Affine3d(Eigen::umeyama(A, B, true));
}

// The points of `V` at the indices `idx`.
inline std::vector<Vec3> gather(const std::vector<Vec3>& V, const std::vector<int>& idx) {
  std::vector<Vec3> out;
  out.reserve(idx.size());
  for (int i : idx) out.push_back(V[i]);
  return out;
}

inline std::vector<Vec3> transformed(const Eigen::Affine3d& T, const std::vector<Vec3>& V) {
  std::vector<Vec3> out;
  out.reserve(V.size());
  for (const Vec3& v : V) out.push_back(T * v);
  return out;
}

}  // namespace facesculpt
