// Optimal-step non-rigid ICP (Amberg, Romdhani and Vetter 2007; docs/design.md#ict): deforms a
// source surface onto a target surface by one affine transform per source vertex, the
// transforms of neighbouring vertices held alike by a stiffness that is lowered stage by stage,
// with landmark pairs pulling from the start.
#pragma once

#include <vector>

#include "bvh.h"
#include "mesh.h"
#include "result.h"

namespace facesculpt {

struct NonrigidIcpOptions {
  // alpha per stage, high to low: how alike neighbouring transforms must be.
  std::vector<double> stiffness = {100, 50, 20, 10, 5, 2, 1};
  int iterations = 4;                // closest-point updates per stage at most
  double landmark_weight = 3;        // beta (a landmark counts like this many data points)
  double translation_weight = 1;     // gamma: the translation part's share of the stiffness
  double max_distance_mm = 15;       // farther matches are dropped
  double max_normal_angle_deg = 60;  // so are matches whose normals disagree more
};

struct LandmarkPair {
  int source = -1;             // source vertex
  Vec3 target = Vec3::Zero();  // where it belongs on the target (mm)
};

struct NonrigidIcpResult {
  std::vector<Vec3> V;              // #V deformed source positions
  std::vector<ClosestPoint> match;  // #V their closest points on the target
  std::vector<char> matched;        // #V 1 where the last stage used the match
};

// source  the surface to deform (positions in mm, polygons); target  the surface to fit, with
// its triangles; weight  #V per source vertex, 0 for vertices no data term may pull (they follow
// their neighbours), 1 for the rest. Fails only on inconsistent input.
Result<NonrigidIcpResult> nonrigid_icp(const Mesh& source, const std::vector<double>& weight, const Mesh& target,
                                       const std::vector<LandmarkPair>& landmarks, const NonrigidIcpOptions& options);

}  // namespace facesculpt
