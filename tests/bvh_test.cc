#include "bvh.h"

#include <gtest/gtest.h>

#include <random>

namespace facesculpt {
namespace {

// A closed unit cube [0,1]^3 as 12 outward-facing triangles.
void cube(std::vector<Vec3>* V, std::vector<Triangle>* T) {
  *V = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const int q[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {2, 3, 7, 6}, {1, 2, 6, 5}, {0, 4, 7, 3}};
  for (auto& f : q) {
    T->push_back({f[0], f[1], f[2]});
    T->push_back({f[0], f[2], f[3]});
  }
}

// n small triangles scattered over [-20, 20]^3.
void triangle_soup(std::mt19937* rng, int n, std::vector<Vec3>* V, std::vector<Triangle>* T) {
  std::uniform_real_distribution<double> u(-20, 20);
  for (int i = 0; i < n; ++i) {
    Vec3 c(u(*rng), u(*rng), u(*rng));
    int b = static_cast<int>(V->size());
    V->push_back(c);
    V->push_back(c + Vec3(u(*rng), u(*rng), u(*rng)) * 0.1);
    V->push_back(c + Vec3(u(*rng), u(*rng), u(*rng)) * 0.1);
    T->push_back({b, b + 1, b + 2});
  }
}

TEST(BvhTest, ClosestPointMatchesBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-20, 20);
  std::vector<Vec3> V;
  std::vector<Triangle> T;
  triangle_soup(&rng, 300, &V, &T);
  TriangleBvh bvh(V, T);
  for (int k = 0; k < 200; ++k) {
    Vec3 p(u(rng), u(rng), u(rng));
    double best = 1e300;
    for (const Triangle& t : T) {
      Vec3 bary;
      best = std::min(best, (closest_on_triangle(p, V[t.a], V[t.b], V[t.c], &bary) - p).norm());
    }
    ClosestPoint c = bvh.closest(p);
    EXPECT_NEAR(c.distance, best, 1e-9);
    const Triangle& t = T[c.triangle];
    Vec3 q = c.barycentric[0] * V[t.a] + c.barycentric[1] * V[t.b] + c.barycentric[2] * V[t.c];
    EXPECT_LT((q - c.point).norm(), 1e-9);
  }
}

TEST(BvhTest, RayCrossingsTellInsideFromOutside) {
  std::vector<Vec3> V;
  std::vector<Triangle> T;
  cube(&V, &T);
  TriangleBvh bvh(V, T);
  const Vec3 d = Vec3(0.31, 0.57, 0.76).normalized();
  EXPECT_EQ(bvh.crossings({0.5, 0.5, 0.5}, d) % 2, 1);
  EXPECT_EQ(bvh.crossings({0.2, 0.7, 0.4}, d) % 2, 1);
  EXPECT_EQ(bvh.crossings({1.5, 0.5, 0.5}, d) % 2, 0);
  EXPECT_EQ(bvh.crossings({-0.5, -0.5, -0.5}, d), 2);
  int tri = -1;
  EXPECT_NEAR(bvh.first_hit({0.5, 0.5, -1}, {0, 0, 1}, 0, &tri), 1.0, 1e-12);
  EXPECT_GE(tri, 0);
  EXPECT_LT(bvh.first_hit({0.5, 0.5, -1}, {0, 0, -1}, 0), 0);
}

// The registration moves the bones between queries and refits one tree instead of building
// one per pose: the answers must be a rebuilt tree's exactly (the closest distance is a
// minimum over triangles, whatever order the tree visits them in), ray queries included.
TEST(BvhTest, ARefittedTreeAnswersAsATreeBuiltOnTheMovedVertices) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-20, 20);
  std::vector<Vec3> V;
  std::vector<Triangle> T;
  triangle_soup(&rng, 400, &V, &T);
  // A pose like the registration's: a turn, an anisotropic scale and a shift, plus a smooth
  // bend, far enough that the stale boxes would miss the moved triangles.
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Vec3(0.2, 1, 0.1).normalized()).toRotationMatrix();
  std::vector<Vec3> W(V.size());
  for (size_t i = 0; i < V.size(); ++i)
    W[i] = R * Vec3(1.2, 0.85, 1.1).asDiagonal() * V[i] + Vec3(3, -2, 5) + Vec3(0, 0.5 * std::sin(V[i].x() / 6), 0);
  TriangleBvh refitted(V, T);
  refitted.refit(W);
  const TriangleBvh rebuilt(W, T);
  int moved = 0;
  for (int k = 0; k < 300; ++k) {
    const Vec3 p(u(rng), u(rng), u(rng));
    const ClosestPoint a = refitted.closest(p), b = rebuilt.closest(p);
    EXPECT_EQ(a.distance, b.distance);
    EXPECT_EQ(a.triangle, b.triangle);
    EXPECT_EQ(a.point, b.point);
    const Vec3 d = Vec3(u(rng), u(rng), u(rng)).normalized();
    EXPECT_EQ(refitted.crossings(p, d), rebuilt.crossings(p, d));
    EXPECT_EQ(refitted.first_hit(p, d, 0), rebuilt.first_hit(p, d, 0));
    moved += TriangleBvh(V, T).closest(p).distance != b.distance;
  }
  // The pose moved the answers: the test would see boxes left where the tree was built.
  EXPECT_GT(moved, 250);
}

}  // namespace
}  // namespace facesculpt
