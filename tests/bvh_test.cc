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

TEST(BvhTest, ClosestPointMatchesBruteForce) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-20, 20);
  std::vector<Vec3> V;
  std::vector<Triangle> T;
  for (int i = 0; i < 300; ++i) {
    Vec3 c(u(rng), u(rng), u(rng));
    int b = static_cast<int>(V.size());
    V.push_back(c);
    V.push_back(c + Vec3(u(rng), u(rng), u(rng)) * 0.1);
    V.push_back(c + Vec3(u(rng), u(rng), u(rng)) * 0.1);
    T.push_back({b, b + 1, b + 2});
  }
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

}  // namespace
}  // namespace facesculpt
