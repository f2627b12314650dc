// The skin as a closed surface, for inside/outside questions about bone: each opening (eyes,
// mouth, neck) is zipped shut between its two halves, split at its leftmost and rightmost
// vertices: closed lips, closed lids, a seal across the neck. (A fan about the centroid would
// put the mouth's seal behind the lips, in front of the teeth.)
#pragma once

#include <vector>

#include "bvh.h"
#include "mesh.h"

namespace facesculpt {

class ClosedSkin {
 public:
  // V  #V skin positions; F  the skin's polygons.
  ClosedSkin(const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F);

  // Inside when rays in 3 fixed directions cross the closed surface an odd number of times
  // (majority of the 3, so a ray grazing an edge cannot decide alone).
  bool inside(const Vec3& p) const;
  // Distance to the closed surface, positive inside, negative outside.
  double signed_depth(const Vec3& p, Vec3* outward = nullptr) const;

  const TriangleBvh& surface() const { return bvh_; }

 private:
  TriangleBvh bvh_;
};

}  // namespace facesculpt
