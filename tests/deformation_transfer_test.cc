// Deformation transfer and non-rigid ICP on small synthetic surfaces (no data): a uniform
// gradient is reproduced exactly, and a plane bends onto a bump.
#include "model/deformation_transfer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "bvh.h"
#include "corpus/nonrigid_icp.h"
#include "test_geometry.h"

namespace facesculpt {
namespace {

using testing::grid;

TEST(DeformationTransferTest, AUniformGradientIsReproducedExactly) {
  const Mesh m = grid(10, 2.0);
  const auto T = triangulate(m.F);
  std::vector<char> held(m.V.size(), 0);
  for (size_t v = 0; v < m.V.size(); ++v) held[v] = m.V[v].x() == 0;
  auto dt = DeformationTransfer::make(m.V, T, held);
  ASSERT_TRUE(dt.ok()) << dt.error();
  // A stretch by 1.5 along x and a shear of z by 0.2 x: d = (0.5 x, 0, 0.2 x).
  Eigen::Matrix3d G;
  G << 1.5, 0, 0, 0, 1, 0, 0.2, 0, 1;
  const auto d = dt->displacement(std::vector<Eigen::Matrix3d>(T.size(), G));
  double worst = 0;
  for (size_t v = 0; v < m.V.size(); ++v)
    worst = std::max(worst, (d[v] - Vec3(0.5 * m.V[v].x(), 0, 0.2 * m.V[v].x())).norm());
  EXPECT_LT(worst, 1e-9);
  // The gradients of that displacement are G again (in the plane; the normal turns with it).
  std::vector<Vec3> moved(m.V.size());
  for (size_t v = 0; v < m.V.size(); ++v) moved[v] = m.V[v] + d[v];
  const auto back = deformation_gradients(m.V, moved, T);
  for (size_t t = 0; t < T.size(); ++t) EXPECT_LT(((back[t] - G) * Vec3(1, 0, 0)).norm(), 1e-9);
  // The identity moves nothing.
  for (const Vec3& x : dt->displacement(std::vector<Eigen::Matrix3d>(T.size(), Eigen::Matrix3d::Identity())))
    EXPECT_LT(x.norm(), 1e-12);
}

TEST(DeformationTransferTest, AnchorsPullTowardTheirOffsets) {
  const Mesh m = grid(10, 2.0);
  const auto T = triangulate(m.F);
  std::vector<char> held(m.V.size(), 0);
  held[0] = 1;
  std::vector<double> w(m.V.size(), 0.0);
  std::vector<Vec3> a(m.V.size(), Vec3::Zero());
  const int far = static_cast<int>(m.V.size()) - 1;
  w[far] = 1e6;
  a[far] = Vec3(0, 0, 5);
  auto dt = DeformationTransfer::make(m.V, T, held, w);
  ASSERT_TRUE(dt.ok()) << dt.error();
  const auto d = dt->displacement(std::vector<Eigen::Matrix3d>(T.size(), Eigen::Matrix3d::Identity()), a);
  EXPECT_NEAR(d[far].z(), 5.0, 1e-3);
  EXPECT_EQ(d[0], Vec3::Zero());
  EXPECT_GT(d[far / 2].z(), 0.5);  // the surface between bends smoothly toward it
  EXPECT_LT(d[far / 2].z(), 4.5);
}

TEST(NonrigidIcpTest, APlaneBendsOntoABump) {
  // Head-sized: a 200 mm plane onto a 20 mm bump 50 mm wide (a cheek's or a nose's relief), on
  // a target 50 mm wider on every side (where a surface ends, matches are dropped).
  const Mesh source = grid(20, 10.0);
  Mesh target = grid(60, 5.0);
  for (Vec3& p : target.V) p -= Vec3(50, 50, 0);
  auto bump = [](const Vec3& p) {
    return 20.0 * std::exp(-((p.x() - 100) * (p.x() - 100) + (p.y() - 100) * (p.y() - 100)) / 2500.0);
  };
  for (Vec3& p : target.V) p.z() = bump(p);
  std::vector<LandmarkPair> landmarks = {{220, Vec3(100, 100, 20)}};  // the centre vertex onto the top
  ASSERT_EQ(source.V[220], Vec3(100, 100, 0));
  auto fit = nonrigid_icp(source, std::vector<double>(source.V.size(), 1.0), target, landmarks, NonrigidIcpOptions{});
  ASSERT_TRUE(fit.ok()) << fit.error();
  const TriangleBvh bvh(target.V, triangulate(target.F));
  auto rms_distance = [&](const std::vector<Vec3>& V, double* worst) {
    double sq = 0;
    *worst = 0;
    for (const Vec3& p : V) {
      const double d = bvh.closest(p).distance;
      sq += d * d / V.size();
      *worst = std::max(*worst, d);
    }
    return std::sqrt(sq);
  };
  double worst0 = 0, worst = 0;
  const double before = rms_distance(source.V, &worst0), after = rms_distance(fit->V, &worst);
  std::printf("plane onto bump: %.3f mm RMS (%.3f before), %.3f mm max; top at %.2f mm\n", after, before, worst,
              fit->V[220].z());
  EXPECT_LT(after, 0.1 * before);  // measured 0.43 against 5.7 mm: what the last stage's stiffness leaves
  EXPECT_LT(worst, 2.0);
  EXPECT_NEAR(fit->V[220].z(), 20.0, 1.0);
  // And the plane's vertices did not bunch up: the grid spacing stays near 10 mm.
  EXPECT_NEAR((fit->V[221] - fit->V[220]).norm(), 10.0, 1.5);
  auto bad = nonrigid_icp(source, {1.0}, target, landmarks, NonrigidIcpOptions{});
  EXPECT_FALSE(bad.ok());
}

TEST(ExpressionTextTest, RoundTripsAndNamesTheBadLine) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("fs_expr_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::vector<Expression> e = {{"jawOpen", {Vec3(0, -1.25, 0.5), Vec3::Zero(), Vec3(0.0004, 0, 0)}},
                               {"eyeBlink_L", {Vec3::Zero(), Vec3(0, -3, 0), Vec3::Zero()}}};
  { std::ofstream(dir / "e.txt") << expressions_text(e, "test"); }
  auto back = read_expressions(dir / "e.txt", 3);
  ASSERT_TRUE(back.ok()) << back.error();
  ASSERT_EQ(back->size(), 2u);
  EXPECT_EQ((*back)[0].name, "jawOpen");
  EXPECT_EQ((*back)[0].delta[0], Vec3(0, -1.25, 0.5));
  EXPECT_EQ((*back)[0].delta[2], Vec3::Zero());  // under 1 um: left out
  EXPECT_EQ((*back)[1].delta[1], Vec3(0, -3, 0));
  for (const auto& [text, needle] :
       std::vector<std::pair<std::string, std::string>>{{"e a\nd 3 0 0 0\n", "e.txt:2: vertex 3 out of range"},
                                                        {"d 0 0 0 0\n", "e.txt:1: an offset before"},
                                                        {"e a\nd 0 nan 0 0\n", "e.txt:2: expected"},
                                                        {"e a\ne a\n", "e.txt:2: expression a appears twice"},
                                                        {"e a\nx\n", "e.txt:2: expected"}}) {
    std::ofstream(dir / "e.txt") << text;
    auto r = read_expressions(dir / "e.txt", 3);
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_NE(r.error().find(needle), std::string::npos) << r.error();
  }
  EXPECT_EQ(mirror_name("eyeBlink_L"), "eyeBlink_R");
  EXPECT_EQ(mirror_name("mouthRight"), "mouthLeft");
  EXPECT_EQ(mirror_name("jawOpen"), "");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace facesculpt
