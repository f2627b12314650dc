// Inside or outside an open surface: the generalized winding number (Jacobson, Kavan and
// Sorkine-Hornung 2013) of a face mesh, exact and by clustered dipoles (Barill et al. 2018), for
// whether the bones are still under the skin after an edit (docs/quality.md#sequences).
#pragma once

#include <vector>

#include "mesh.h"

namespace facesculpt {

// w(p) = (1 / 4 pi) sum_t Omega_t(p): 1 inside a closed surface, 0 outside, and for an open one
// (the face ends at the neck) a smooth value that is still near 1 deep inside and about 1/2
// across an opening: a point is inside when w > 1/2. Summed exactly over the 7,284 triangles of
// the test model's face a point costs about 0.2 ms, too slow for thousands of bone vertices after
// every op, so far triangles are taken in clusters by their dipole (first order): a cluster of
// vector area N = sum_t (1/2)(B - A) x (C - A) about its area-weighted centroid q, seen from a
// point farther than kBeta times its radius r (its farthest vertex from q), contributes
// (q - p) . N / |q - p|^3. The clusters are the cells of nested grids (80, 40, 20, 10, 5 mm, by
// the triangles' centroids on the face given to the constructor): a cell too near is opened into
// its sub-cells, a finest cell too near summed exactly.
class WindingNumber {
 public:
  static constexpr double kBeta = 4;

  // X  #V by 3 positions the clusters are made on; T  #T triangles. The sign is fixed so that
  // the middle of X's bounding box counts as inside.
  WindingNumber(const std::vector<Vec3>& X, std::vector<Triangle> T);

  // Moves the surface to X (#V by 3, the same triangles), keeping the clusters.
  void set_face(const std::vector<Vec3>& X);

  double exact(const Vec3& p) const;
  double fast(const Vec3& p) const;
  size_t clusters() const { return nodes_.size(); }

 private:
  struct Node {
    std::vector<int> triangles, children;
    Vec3 centre = Vec3::Zero(), area = Vec3::Zero();
    double radius = 0;
  };
  double fast(const Node& c, const Vec3& p) const;

  std::vector<Triangle> T_;
  std::vector<Node> nodes_;
  std::vector<int> roots_;
  std::vector<Vec3> X_;
  int sign_ = 1;
};

}  // namespace facesculpt
