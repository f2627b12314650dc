// An axis-aligned bounding-box tree over a triangle mesh for the geometric queries the corpus
// needs: closest point on the surface (skin thickness), ray crossings (inside/outside), and
// first hit (picking and visibility).
#pragma once

#include <vector>

#include "mesh.h"

namespace facesculpt {

struct ClosestPoint {
  double distance = 0;
  Vec3 point = Vec3::Zero();
  int triangle = -1;
  Vec3 barycentric = Vec3::Zero();  // weights of the triangle's a, b, c
};

class TriangleBvh {
 public:
  TriangleBvh() = default;
  // V  #V by 3 positions; T  #T triangles. Copies both.
  TriangleBvh(const std::vector<Vec3>& V, const std::vector<Triangle>& T);

  // Moves the vertices to V (#V by 3, as many as the tree was built on; the same triangles) and
  // refits every box to them, bottom-up, keeping the tree. Queries stay exact whatever V is;
  // they are as fast as a rebuilt tree's while V is a smooth or rigid motion of the positions
  // the tree was built on. O(#T), against the build's O(#T log #T).
  void refit(const std::vector<Vec3>& V);

  ClosestPoint closest(const Vec3& p) const;
  // Number of surface crossings of the ray o + t d, t > 0 (d need not be unit length).
  int crossings(const Vec3& o, const Vec3& d) const;
  // Smallest t > t_min of a hit, or a negative value when the ray misses; `triangle` gets the
  // hit triangle.
  double first_hit(const Vec3& o, const Vec3& d, double t_min, int* triangle = nullptr) const;

  const std::vector<Vec3>& vertices() const { return V_; }
  const std::vector<Triangle>& triangles() const { return T_; }

 private:
  struct Node {
    Vec3 lo, hi;
    int left = -1, right = -1;  // children, or -1 for a leaf
    int begin = 0, end = 0;     // leaf range in order_
  };
  int build(int begin, int end);
  template <class Visit>
  void walk_ray(const Vec3& o, const Vec3& d, Visit&& visit) const;

  std::vector<Vec3> V_;
  std::vector<Triangle> T_;
  std::vector<int> order_;
  std::vector<Node> nodes_;
};

// Closest point on triangle (a, b, c) to p, with barycentric weights (Ericson, RTCD 5.1.5).
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, Vec3* bary);

}  // namespace facesculpt
