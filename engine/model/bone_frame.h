// The direction from a bone triangle to the skin above it, kept in the triangle's own frame so
// that it turns with the bone: e1 along edge ab, n the triangle normal (oriented by `outward`),
// e2 = n x e1.
#pragma once

#include "mesh.h"
#include "model/model.h"

namespace facesculpt {

// Frame of triangle (a, b, c); n flipped to agree with `outward`.
inline void triangle_frame(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& outward, Vec3* e1, Vec3* e2,
                           Vec3* n) {
  *n = (b - a).cross(c - a).normalized();
  if (n->dot(outward) < 0) *n = -*n;
  *e1 = (b - a).normalized();
  *e2 = n->cross(*e1);
}

// World direction of frame coefficients f on triangle (a, b, c).
inline Vec3 frame_direction(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& outward, const Vec3& f) {
  Vec3 e1, e2, n;
  triangle_frame(a, b, c, outward, &e1, &e2, &n);
  return f[0] * e1 + f[1] * e2 + f[2] * n;
}

// An anatomical sample's point on bone V (#B, the sample's bone in its current shape and
// pose) plus its bake offset, and its bone-to-skin direction there.
inline void sample_on_bone(const AnatomicalSample& a, const BoneModel& bone, const std::vector<Vec3>& V, Vec3* point,
                           Vec3* direction) {
  const Triangle& t = bone.triangles[a.triangle];
  *point = a.barycentric[0] * V[t.a] + a.barycentric[1] * V[t.b] + a.barycentric[2] * V[t.c] +
           frame_direction(V[t.a], V[t.b], V[t.c], a.normal, a.offset);
  *direction = frame_direction(V[t.a], V[t.b], V[t.c], a.normal, a.frame);
}

}  // namespace facesculpt
