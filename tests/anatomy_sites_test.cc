// Where the anatomical term samples the skin and what each site weighs, on a flat grid (no data):
// farthest-point sites spread evenly, and their cells split the covered skin's area.
#include "model/anatomy_sites.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "test_geometry.h"

namespace facesculpt {
namespace {

using testing::grid;

TEST(AnatomySitesTest, FarthestPointSitesSpreadEvenlyWhateverTheVertexOrder) {
  // A 20 x 20 mm grid whose candidates come in the order of a dense corner first: a stride over
  // that order would crowd the corner, farthest points do not.
  const Mesh m = grid(20, 1.0);
  std::vector<int> candidates(m.V.size());
  std::iota(candidates.begin(), candidates.end(), 0);
  std::sort(candidates.begin(), candidates.end(), [&](int a, int b) { return m.V[a].norm() < m.V[b].norm(); });
  const std::vector<int> sites = farthest_point_sites(m.V, candidates, 16);
  ASSERT_EQ(sites.size(), 16u);
  EXPECT_TRUE(std::is_sorted(sites.begin(), sites.end()));
  EXPECT_EQ(std::adjacent_find(sites.begin(), sites.end()), sites.end());
  // 16 sites on 400 mm^2: 5 mm apart on a regular lattice. Farthest points keep at least
  // two thirds of that between any two, and leave no point farther from a site than the
  // closest two sites are apart (each site was the farthest point when it was picked), nor
  // than 5 mm.
  double closest_pair = 1e9, farthest_point = 0;
  for (size_t i = 0; i < sites.size(); ++i)
    for (size_t j = i + 1; j < sites.size(); ++j)
      closest_pair = std::min(closest_pair, (m.V[sites[i]] - m.V[sites[j]]).norm());
  for (const Vec3& p : m.V) {
    double d = 1e9;
    for (int s : sites) d = std::min(d, (p - m.V[s]).norm());
    farthest_point = std::max(farthest_point, d);
  }
  EXPECT_GT(closest_pair, 5.0 * 2 / 3);
  EXPECT_LE(farthest_point, closest_pair);
  EXPECT_LE(farthest_point, 5.0);
  // More than there are candidates: every candidate once.
  EXPECT_EQ(farthest_point_sites(m.V, {3, 1, 2}, 10), (std::vector<int>{1, 2, 3}));
  EXPECT_TRUE(farthest_point_sites(m.V, {}, 4).empty());
}

TEST(AnatomySitesTest, CellsSplitTheCoveredSkinsArea) {
  const Mesh m = grid(20, 1.0);
  const auto T = triangulate(m.F);
  // Covered: the left half (x <= 9) and an island at x >= 15 that no site reaches through
  // covered vertices.
  std::vector<char> covered(m.V.size(), 0);
  std::vector<int> left, island;
  for (size_t v = 0; v < m.V.size(); ++v) {
    if (m.V[v].x() <= 9) covered[v] = 1, left.push_back(int(v));
    if (m.V[v].x() >= 15) covered[v] = 1, island.push_back(int(v));
  }
  const std::vector<int> sites = farthest_point_sites(m.V, left, 6);
  const std::vector<double> area = site_areas(m.V, T, covered, sites);
  ASSERT_EQ(area.size(), sites.size());
  // The cells hold every covered vertex of the left half and nothing of the island: their areas
  // sum to the left half's vertex areas.
  const std::vector<double> va = vertex_areas(m.V, T);
  double left_area = 0;
  for (int v : left) left_area += va[v];
  EXPECT_NEAR(std::accumulate(area.begin(), area.end(), 0.0), left_area, 1e-9);
  // Evenly spread sites stand for similar areas (a lattice would give 1/6 each).
  for (double a : area) {
    EXPECT_GT(a, left_area / 6 / 2);
    EXPECT_LT(a, left_area / 6 * 2);
  }
  // A site on the island stands for the island alone.
  const std::vector<double> both = site_areas(m.V, T, covered, {sites[0], island[0]});
  double island_area = 0;
  for (int v : island) island_area += va[v];
  EXPECT_NEAR(both[1], island_area, 1e-9);
  EXPECT_NEAR(both[0], left_area, 1e-9);
}

}  // namespace
}  // namespace facesculpt
