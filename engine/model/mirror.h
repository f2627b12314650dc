// Mirror maps of the head frame's midplane x = 0 (docs/design.md#symmetry): which vertex, or
// which point of a surface, lies at each vertex's mirror image (-x, y, z), and the mirror image
// of a shape through such a map. A symmetric model trains on each subject and its mirror image.
#pragma once

#include <vector>

#include "mesh.h"
#include "model/character_rig.h"
#include "model/subdivision.h"

namespace facesculpt {

// The reflection M: (x, y, z) -> (-x, y, z).
inline Vec3 reflected(const Vec3& x) { return Vec3(-x.x(), x.y(), x.z()); }

// For each vertex of V (#V by 3), the vertex nearest its mirror image, as an involution
// (m[m[v]] == v) wherever the pairs allow: candidates matched greedily from the closest, so that
// two vertices never claim one partner. For a face that is only nearly symmetric.
std::vector<int> nearest_mirror_map(const std::vector<Vec3>& V);

// The exact mirror map of a face cut from MakeHuman's base mesh (mirror-symmetric to the last
// digit, cropped symmetrically), subdivided by `sub` from `coarse_vertices` corpus vertices:
// a bijection with the midline vertices their own mirror. Empty where the rig has no base mesh
// for the face, or a vertex finds no partner within 0.01 mm (a crop that is not symmetric).
std::vector<int> exact_mirror_map(const CharacterRig& rig, const Subdivision& sub, size_t coarse_vertices);

// A point of a triangle mesh: triangle index and barycentric weights of its a, b, c.
struct SurfacePoint {
  int triangle = -1;
  Vec3 barycentric = Vec3::Zero();
};

// For each vertex of the mesh (V, T) (#V by 3; #T triangles), the point of the surface nearest
// its mirror image: the mirror map of a mesh whose triangulation is not symmetric (the bones'
// template), a linear map that every shape of that topology shares.
std::vector<SurfacePoint> surface_mirror_map(const std::vector<Vec3>& V, const std::vector<Triangle>& T);

// The mirror image of P (#V by 3) through a vertex map: out[v] = M P[map[v]].
std::vector<Vec3> mirrored(const std::vector<Vec3>& P, const std::vector<int>& map);

// The mirror image of P (#V by 3, the topology `map` was made on) through a surface map:
// out[v] = M sum_j b_j P[T[t_v].j].
std::vector<Vec3> mirrored(const std::vector<Vec3>& P, const std::vector<SurfacePoint>& map,
                           const std::vector<Triangle>& T);

}  // namespace facesculpt
