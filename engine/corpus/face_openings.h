// The lids and lips of a face mesh: the boundary arcs of its eye and mouth openings between
// their corners, and an eye's opening seen from the front, for registering the lids and lips of
// another face model onto them and for checking that an expression closes what it should.
#pragma once

#include <vector>

#include "bvh.h"
#include "mesh.h"
#include "result.h"

namespace facesculpt {

// Each arc runs from the inner (lids) or right (lips) corner to the other, corners included.
struct FaceOpenings {
  std::vector<int> upper_lid[2], lower_lid[2];  // [0] the subject's left eye (+X), [1] the right
  std::vector<int> upper_lip, lower_lip;
};

// The arcs of the boundary loops through the corner vertices (eye_inner/eye_outer per side,
// [0] left; mouth corners left, right). Fails when a corner is on no boundary loop or two
// corners of one opening are on different loops.
Result<FaceOpenings> find_face_openings(const Mesh& face, const int eye_inner[2], const int eye_outer[2],
                                        int mouth_corner_l, int mouth_corner_r);

// The middle vertex of an arc (by arc length).
int arc_middle(const std::vector<Vec3>& V, const std::vector<int>& arc);

// An eye's opening seen from the front (-Z rays, columns 0.5 mm apart between the corners, rows
// 0.1 mm apart): a ray is open where it meets no skin within `depth_mm` behind the corners.
struct EyeAperture {
  double gap_mm = 0;                 // the tallest open run of any column (0: closed)
  Vec3 upper_margin = Vec3::Zero();  // at the middle column: the skin just above its open run
  Vec3 lower_margin = Vec3::Zero();  // and just below it (both the corners' midpoint when closed)
};
EyeAperture eye_aperture(const TriangleBvh& skin, const Vec3& inner, const Vec3& outer, double depth_mm = 10);

}  // namespace facesculpt
