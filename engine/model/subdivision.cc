#include "model/subdivision.h"

#include <limits>
#include <map>

namespace facesculpt {

Subdivision catmull_clark(int nv, const std::vector<std::vector<int>>& F) {
  std::map<std::pair<int, int>, int> edge_id;
  std::vector<std::pair<int, int>> edges;
  std::vector<std::vector<int>> edge_faces;
  for (size_t f = 0; f < F.size(); ++f)
    for (size_t k = 0; k < F[f].size(); ++k) {
      int a = F[f][k], b = F[f][(k + 1) % F[f].size()];
      auto key = std::minmax(a, b);
      auto [it, fresh] = edge_id.insert({{key.first, key.second}, static_cast<int>(edges.size())});
      if (fresh) {
        edges.push_back({key.first, key.second});
        edge_faces.emplace_back();
      }
      edge_faces[it->second].push_back(static_cast<int>(f));
    }
  const int ne = static_cast<int>(edges.size()), nf = static_cast<int>(F.size());
  std::vector<Eigen::Triplet<double>> t;
  // Face points: the mean of the face's vertices. Rows nv + ne + f.
  auto face_row = [&](int f) { return nv + ne + f; };
  std::vector<std::vector<std::pair<int, double>>> face_stencil(nf);
  for (int f = 0; f < nf; ++f)
    for (int v : F[f]) face_stencil[f].push_back({v, 1.0 / F[f].size()});
  for (int f = 0; f < nf; ++f)
    for (auto [v, w] : face_stencil[f]) t.emplace_back(face_row(f), v, w);
  // Edge points: interior (v0 + v1 + f0 + f1) / 4, boundary (v0 + v1) / 2.
  std::vector<char> boundary_vertex(nv, 0);
  std::vector<std::vector<int>> vertex_edges(nv), vertex_faces(nv);
  for (int e = 0; e < ne; ++e) {
    auto [a, b] = edges[e];
    vertex_edges[a].push_back(e);
    vertex_edges[b].push_back(e);
    if (edge_faces[e].size() == 2) {
      t.emplace_back(nv + e, a, 0.25);
      t.emplace_back(nv + e, b, 0.25);
      for (int f : edge_faces[e])
        for (auto [v, w] : face_stencil[f]) t.emplace_back(nv + e, v, 0.25 * w);
    } else {
      t.emplace_back(nv + e, a, 0.5);
      t.emplace_back(nv + e, b, 0.5);
      boundary_vertex[a] = boundary_vertex[b] = 1;
    }
  }
  for (int f = 0; f < nf; ++f)
    for (int v : F[f]) vertex_faces[v].push_back(f);
  // Vertex points: interior (Q + 2R + (n - 3) P) / n with Q the mean face point, R the mean
  // edge midpoint; boundary (6P + a + b) / 8 over its two boundary neighbours.
  for (int v = 0; v < nv; ++v) {
    const int n = static_cast<int>(vertex_edges[v].size());
    if (n == 0) {
      t.emplace_back(v, v, 1.0);
      continue;
    }
    if (boundary_vertex[v]) {
      std::vector<int> nb;
      for (int e : vertex_edges[v])
        if (edge_faces[e].size() < 2) nb.push_back(edges[e].first == v ? edges[e].second : edges[e].first);
      if (nb.size() == 2) {
        t.emplace_back(v, v, 0.75);
        t.emplace_back(v, nb[0], 0.125);
        t.emplace_back(v, nb[1], 0.125);
      } else {
        t.emplace_back(v, v, 1.0);  // a corner where boundaries meet: keep it
      }
      continue;
    }
    const double nn = n;
    t.emplace_back(v, v, (nn - 3) / nn);
    for (int f : vertex_faces[v])
      for (auto [u, w] : face_stencil[f]) t.emplace_back(v, u, w / (vertex_faces[v].size() * nn));
    for (int e : vertex_edges[v]) {
      // 2R / n with R the mean of edge midpoints (v + u) / 2.
      t.emplace_back(v, edges[e].first, 1.0 / (nn * nn));
      t.emplace_back(v, edges[e].second, 1.0 / (nn * nn));
    }
  }
  Subdivision s;
  s.S.resize(nv + ne + nf, nv);
  s.S.setFromTriplets(t.begin(), t.end());
  for (int f = 0; f < nf; ++f) {
    const auto& face = F[f];
    const int k = static_cast<int>(face.size());
    for (int j = 0; j < k; ++j) {
      int v = face[j], next = face[(j + 1) % k], prev = face[(j + k - 1) % k];
      int e_next = nv + edge_id.at(std::minmax(v, next)), e_prev = nv + edge_id.at(std::minmax(prev, v));
      s.F.push_back({v, e_next, face_row(f), e_prev});
    }
  }
  return s;
}

Result<std::vector<std::vector<int>>> coarser_faces(const std::vector<std::vector<int>>& F) {
  // The old vertices come first (catmull_clark's order): every corner is below every face point.
  int corners = 0, face_points = std::numeric_limits<int>::max();
  for (const auto& q : F) {
    if (q.size() != 4) return fail("levels of detail: the faces are not Catmull-Clark quads");
    corners = std::max(corners, q[0] + 1);
    face_points = std::min(face_points, q[2]);
  }
  if (corners > face_points) return fail("levels of detail: the faces are not one Catmull-Clark level");
  std::vector<std::vector<int>> out;
  for (size_t i = 0; i < F.size();) {
    std::vector<int> polygon;
    size_t j = i;
    for (; j < F.size() && F[j][2] == F[i][2]; ++j) polygon.push_back(F[j][0]);
    if (polygon.size() < 3) return fail("levels of detail: a coarse polygon with fewer than 3 corners");
    out.push_back(std::move(polygon));
    i = j;
  }
  return out;
}

Subdivision catmull_clark(int nv, const std::vector<std::vector<int>>& F, int levels) {
  Subdivision total;
  total.S.resize(nv, nv);
  total.S.setIdentity();
  total.F = F;
  for (int l = 0; l < levels; ++l) {
    Subdivision step = catmull_clark(static_cast<int>(total.S.rows()), total.F);
    total.S = (step.S * total.S).pruned();
    total.F = std::move(step.F);
  }
  return total;
}

namespace {

// Rows y = S x of per-vertex vectors (positions, texture coordinates): one stencil for all.
template <int D>
std::vector<Eigen::Matrix<double, D, 1>> apply_stencil(const Subdivision& s,
                                                       const std::vector<Eigen::Matrix<double, D, 1>>& V) {
  Eigen::Matrix<double, Eigen::Dynamic, D> X(V.size(), D);
  for (size_t i = 0; i < V.size(); ++i) X.row(i) = V[i].transpose();
  const Eigen::Matrix<double, Eigen::Dynamic, D> Y = s.S * X;
  std::vector<Eigen::Matrix<double, D, 1>> out(Y.rows());
  for (Eigen::Index i = 0; i < Y.rows(); ++i) out[i] = Y.row(i).transpose();
  return out;
}

}  // namespace

std::vector<Vec3> subdivide_positions(const Subdivision& s, const std::vector<Vec3>& V) {
  return apply_stencil<3>(s, V);
}

std::vector<Vec2> subdivide_uvs(const Subdivision& s, const std::vector<Vec2>& uv) { return apply_stencil<2>(s, uv); }

}  // namespace facesculpt
