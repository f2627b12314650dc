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

// What orients an anatomical sample's triangle frame on any shape of its bone: the triangle's
// normal on the mean bone, turned to the skin (a.normal), as the model builder oriented it for
// every subject. Orienting by the bone-to-skin direction itself would flip the frame where that
// direction lies nearly in the triangle's plane (an edge seen from the skin) as soon as the
// bone changes a little: a jump in E_A that a solve in the bones' coefficients runs into.
inline Vec3 sample_outward(const AnatomicalSample& a, const BoneModel& bone) {
  const Triangle& t = bone.triangles[a.triangle];
  const Vec3 n = (bone.mean[t.b] - bone.mean[t.a]).cross(bone.mean[t.c] - bone.mean[t.a]);
  return n.dot(a.normal) < 0 ? Vec3(-n) : n;
}

// The sample's triangle frame on bone V (#B, the bone in its current shape and pose).
inline void sample_frame(const AnatomicalSample& a, const BoneModel& bone, const std::vector<Vec3>& V, Vec3* e1,
                         Vec3* e2, Vec3* n) {
  const Triangle& t = bone.triangles[a.triangle];
  triangle_frame(V[t.a], V[t.b], V[t.c], sample_outward(a, bone), e1, e2, n);
}

// An anatomical sample's point on its triangle (A, B, C: the triangle's vertices in the bone's
// current shape and pose) plus its bake offset, and its bone-to-skin direction there, both in
// sample_frame's frame.
inline void sample_on_triangle(const AnatomicalSample& a, const BoneModel& bone, const Vec3& A, const Vec3& B,
                               const Vec3& C, Vec3* point, Vec3* direction) {
  Vec3 e1, e2, n;
  triangle_frame(A, B, C, sample_outward(a, bone), &e1, &e2, &n);
  *point = a.barycentric[0] * A + a.barycentric[1] * B + a.barycentric[2] * C + a.offset[0] * e1 + a.offset[1] * e2 +
           a.offset[2] * n;
  *direction = a.frame[0] * e1 + a.frame[1] * e2 + a.frame[2] * n;
}

// The same on bone V (#B).
inline void sample_on_bone(const AnatomicalSample& a, const BoneModel& bone, const std::vector<Vec3>& V, Vec3* point,
                           Vec3* direction) {
  const Triangle& t = bone.triangles[a.triangle];
  sample_on_triangle(a, bone, V[t.a], V[t.b], V[t.c], point, direction);
}

}  // namespace facesculpt
