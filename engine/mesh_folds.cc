#include "mesh_folds.h"

#include <algorithm>
#include <map>
#include <utility>

namespace facesculpt {

std::vector<std::vector<int>> triangle_neighbours(const std::vector<Triangle>& T) {
  std::map<std::pair<int, int>, std::vector<int>> by_edge;
  for (size_t t = 0; t < T.size(); ++t)
    for (auto [a, b] : {std::pair{T[t].a, T[t].b}, std::pair{T[t].b, T[t].c}, std::pair{T[t].c, T[t].a}})
      by_edge[{std::min(a, b), std::max(a, b)}].push_back(int(t));
  std::vector<std::vector<int>> out(T.size());
  for (const auto& [edge, ts] : by_edge)
    for (int t : ts)
      for (int u : ts)
        if (u != t) out[t].push_back(u);
  return out;
}

std::vector<char> turned_triangles(const std::vector<Triangle>& T, const std::vector<Vec3>& X,
                                   const std::vector<Vec3>& R) {
  std::vector<char> out(T.size());
  for (size_t t = 0; t < T.size(); ++t) out[t] = area_normal(X, T[t]).dot(area_normal(R, T[t])) <= 0;
  return out;
}

std::vector<char> folded_triangles(const std::vector<Triangle>& T, const std::vector<std::vector<int>>& neighbours,
                                   const std::vector<Vec3>& X) {
  std::vector<Vec3> n(T.size());
  for (size_t t = 0; t < T.size(); ++t) n[t] = area_normal(X, T[t]);
  std::vector<char> out(T.size());
  for (size_t t = 0; t < T.size(); ++t) {
    Vec3 around = Vec3::Zero();
    for (int u : neighbours[t]) around += n[u];
    out[t] = !neighbours[t].empty() && n[t].dot(around) <= 0;
  }
  return out;
}

}  // namespace facesculpt
