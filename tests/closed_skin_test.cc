#include "corpus/closed_skin.h"

#include <gtest/gtest.h>

namespace facesculpt {
namespace {

// A box 0 <= x <= 4, 0 <= y <= 2, 0 <= z <= 2 built of quads with its +Z side (the "face")
// made of two flaps that leave a slit along y = 1, like closed lips, and its -Y side missing,
// like a neck opening.
Mesh open_box() {
  Mesh m;
  auto v = [&](double x, double y, double z) {
    m.V.push_back({x, y, z});
    return static_cast<int>(m.V.size()) - 1;
  };
  // Corners.
  int a = v(0, 0, 0), b = v(4, 0, 0), c = v(4, 2, 0), d = v(0, 2, 0);
  int e = v(0, 0, 2), f = v(4, 0, 2), g = v(4, 2, 2), h = v(0, 2, 2);
  // Slit on the front face: upper and lower lip edges (separate vertices), meeting at the
  // corners x = 1 and x = 3.
  int l = v(0, 1, 2), r = v(4, 1, 2);
  int cl = v(1, 1, 2), cr = v(3, 1, 2), up = v(2, 1.05, 2), lo = v(2, 0.95, 2);
  m.F = {{a, d, c, b},     // back (z = 0), facing -Z
         {d, h, g, c},     // top (y = 2)
         {a, b, f, e},     // bottom (y = 0): kept closed
         {b, c, g, r, f},  // right (x = 4)
         {a, e, l, h, d},  // left (x = 0)
         // front, upper half (y >= 1) and lower half (y <= 1), split by the slit cl-up-cr / cl-lo-cr
         {l, cl, up, cr, r, g, h},
         {e, f, r, cr, lo, cl, l}};
  // Remove the top face to make a second opening ("neck").
  m.F.erase(m.F.begin() + 1);
  return m;
}

TEST(ClosedSkinTest, ZippedOpeningsMakeAClosedSurface) {
  Mesh m = open_box();
  ASSERT_EQ(boundary_loops(m.F).size(), 2u);  // slit and top
  ClosedSkin skin(m.V, m.F);
  // Behind the slit (a tooth behind closed lips) is inside; in front of it is outside.
  EXPECT_TRUE(skin.inside({2, 1, 1.8}));
  EXPECT_TRUE(skin.inside({2, 1.9, 1}));  // just under the zipped top opening
  EXPECT_FALSE(skin.inside({2, 1, 2.2}));
  EXPECT_FALSE(skin.inside({2, 2.3, 1}));
  EXPECT_FALSE(skin.inside({-1, 1, 1}));
  Vec3 out;
  EXPECT_NEAR(skin.signed_depth({2, 1, 1.8}, &out), 0.2, 1e-9);
  EXPECT_NEAR(out.z(), 1.0, 1e-9);
  EXPECT_NEAR(skin.signed_depth({2, 1.5, 2.5}), -0.5, 1e-9);
}

}  // namespace
}  // namespace facesculpt
