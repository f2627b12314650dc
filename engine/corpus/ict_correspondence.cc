#include "corpus/ict_correspondence.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "bvh.h"
#include "corpus/face_openings.h"
#include "corpus/nonrigid_icp.h"

namespace facesculpt {
namespace {

// Skin landmark name -> iBUG 68 index (or the mean of two indices).
struct NamedPair {
  const char* name;
  int a, b;
};
constexpr NamedPair kPairs[] = {
    {"nasion", 27, 27},      {"nose_tip", 30, 30},       {"subnasale", 33, 33},   {"eye_outer_r", 36, 36},
    {"eye_inner_r", 39, 39}, {"eye_inner_l", 42, 42},    {"eye_outer_l", 45, 45}, {"mouth_corner_r", 48, 48},
    {"upper_lip", 51, 51},   {"mouth_corner_l", 54, 54}, {"lower_lip", 57, 57},
};

}  // namespace

Result<IctCorrespondence> register_ict(const IctFace& ict, const Mesh& skin, const std::vector<Landmark>& landmarks) {
  IctCorrespondence c;
  const auto& IV = ict.skin.V;
  auto ict_point = [&](int a, int b) { return Vec3(0.5 * (IV[ict.landmarks68[a]] + IV[ict.landmarks68[b]])); };
  std::vector<int> src;
  std::vector<Vec3> dst;  // ICT frame
  for (const NamedPair& p : kPairs) {
    int v = landmark_vertex(landmarks, p.name);
    if (v < 0) return fail(std::string("ICT correspondence: the skin has no landmark ") + p.name);
    src.push_back(v);
    dst.push_back(ict_point(p.a, p.b));
  }
  // The similarity from the named points, ICT -> skin.
  Eigen::Matrix3Xd A(3, src.size()), B(3, src.size());
  for (size_t k = 0; k < src.size(); ++k) {
    A.col(k) = dst[k];
    B.col(k) = skin.V[src[k]];
  }
  const Eigen::Matrix4d S = Eigen::umeyama(A, B, true);
  c.scale = S.block<3, 3>(0, 0).col(0).norm();
  c.rotation = S.block<3, 3>(0, 0) / c.scale;
  c.translation = S.block<3, 1>(0, 3);
  auto to_skin = [&](const Vec3& p) { return Vec3(c.scale * c.rotation * p + c.translation); };
  Mesh target{std::vector<Vec3>(IV.size()), ict.skin.F};
  for (size_t v = 0; v < IV.size(); ++v) target.V[v] = to_skin(IV[v]);
  double sim = 0;
  for (size_t k = 0; k < src.size(); ++k) sim += (to_skin(dst[k]) - skin.V[src[k]]).squaredNorm();
  c.similarity_rms_mm = std::sqrt(sim / src.size());

  // The lids and inner lips pull too: each lid's margin onto the mean of ICT's two points on it
  // (iBUG 37/38 and 40/41 on the right lids, 43/44 and 46/47 on the left), the middle of each
  // inner lip's arc onto ICT's (62, 66).
  const int inner[2] = {landmark_vertex(landmarks, "eye_inner_l"), landmark_vertex(landmarks, "eye_inner_r")};
  const int outer[2] = {landmark_vertex(landmarks, "eye_outer_l"), landmark_vertex(landmarks, "eye_outer_r")};
  auto openings = find_face_openings(skin, inner, outer, landmark_vertex(landmarks, "mouth_corner_l"),
                                     landmark_vertex(landmarks, "mouth_corner_r"));
  if (!openings) return openings.error_with("ICT correspondence: ");
  std::vector<LandmarkPair> pairs;
  for (size_t k = 0; k < src.size(); ++k) pairs.push_back({src[k], to_skin(dst[k])});
  // The lid margins: the skin vertices nearest the aperture's edges seen from the front.
  const TriangleBvh skin_bvh(skin.V, triangulate(skin.F));
  auto nearest = [&](const Vec3& p) {
    int best = 0;
    for (int v = 1; v < static_cast<int>(skin.V.size()); ++v)
      if ((skin.V[v] - p).squaredNorm() < (skin.V[best] - p).squaredNorm()) best = v;
    return best;
  };
  for (int s = 0; s < 2; ++s) {
    const EyeAperture a = eye_aperture(skin_bvh, skin.V[inner[s]], skin.V[outer[s]]);
    const int up[2][2] = {{43, 44}, {37, 38}}, low[2][2] = {{46, 47}, {40, 41}};
    pairs.push_back({nearest(a.upper_margin), to_skin(ict_point(up[s][0], up[s][1]))});
    pairs.push_back({nearest(a.lower_margin), to_skin(ict_point(low[s][0], low[s][1]))});
  }
  pairs.push_back({arc_middle(skin.V, openings->upper_lip), to_skin(ict_point(62, 62))});
  pairs.push_back({arc_middle(skin.V, openings->lower_lip), to_skin(ict_point(66, 66))});

  NonrigidIcpOptions opt;
  auto fit = nonrigid_icp(skin, std::vector<double>(skin.V.size(), 1.0), target, pairs, opt);
  if (!fit) return fit.error_with("ICT correspondence: ");
  c.fitted = fit->V;
  c.skin = skin.V;
  c.ict_aligned = target.V;
  c.ict_faces = ict.skin.F;
  c.ict_triangles = triangulate(ict.skin.F);
  c.skin_triangles = triangulate(skin.F);

  // Skin -> ICT: each fitted vertex's closest point, where the ICP used it; the fit is measured
  // over the face part.
  const int nv = static_cast<int>(skin.V.size());
  auto on_face = [&](int t) {
    const Triangle& T = c.ict_triangles[t];
    return T.a < ict.face_vertices && T.b < ict.face_vertices && T.c < ict.face_vertices;
  };
  c.skin_to_ict.triangle.assign(nv, -1);
  c.skin_to_ict.barycentric.assign(nv, Vec3::Zero());
  double sum = 0;
  for (int v = 0; v < nv; ++v) {
    const ClosestPoint& m = fit->match[v];
    if (!fit->matched[v] || m.triangle < 0) continue;
    c.skin_to_ict.triangle[v] = m.triangle;
    c.skin_to_ict.barycentric[v] = m.barycentric;
    if (!on_face(m.triangle)) continue;
    sum += m.distance * m.distance;
    c.fit_max_mm = std::max(c.fit_max_mm, m.distance);
    ++c.fit_vertices;
  }
  c.fit_rms_mm = c.fit_vertices ? std::sqrt(sum / c.fit_vertices) : 0;
  double lm = 0;
  for (const LandmarkPair& p : pairs) lm += (c.fitted[p.source] - p.target).squaredNorm();
  c.landmark_rms_mm = std::sqrt(lm / pairs.size());

  // The ICT triangle under each skin triangle (by its fitted centroid).
  const TriangleBvh ict_bvh(target.V, c.ict_triangles);
  c.ict_under_skin_triangle.assign(c.skin_triangles.size(), -1);
  for (size_t t = 0; t < c.skin_triangles.size(); ++t) {
    const Triangle& T = c.skin_triangles[t];
    if (c.skin_to_ict.triangle[T.a] < 0 || c.skin_to_ict.triangle[T.b] < 0 || c.skin_to_ict.triangle[T.c] < 0) continue;
    ClosestPoint m = ict_bvh.closest((c.fitted[T.a] + c.fitted[T.b] + c.fitted[T.c]) / 3);
    c.ict_under_skin_triangle[t] = m.triangle;
  }
  // ICT face vertices -> the fitted skin.
  const TriangleBvh fitted_bvh(c.fitted, c.skin_triangles);
  c.ict_to_skin.triangle.resize(ict.face_vertices);
  c.ict_to_skin.barycentric.resize(ict.face_vertices);
  for (int v = 0; v < ict.face_vertices; ++v) {
    ClosestPoint m = fitted_bvh.closest(target.V[v]);
    c.ict_to_skin.triangle[v] = m.triangle;
    c.ict_to_skin.barycentric[v] = m.barycentric;
  }
  return c;
}

std::string correspondence_text(const IctCorrespondence& c) {
  std::string out = "# facesculpt: the ICT skin's correspondence with the template skin (docs/corpus.md)\n";
  char buf[160];
  auto map = [&](char tag, const SurfaceMap& m) {
    for (size_t v = 0; v < m.triangle.size(); ++v) {
      const Vec3& b = m.barycentric[v];
      std::snprintf(buf, sizeof buf, "%c %zu %d %.6f %.6f %.6f\n", tag, v, m.triangle[v], b[0], b[1], b[2]);
      out += buf;
    }
  };
  map('s', c.skin_to_ict);
  map('i', c.ict_to_skin);
  for (auto [tag, T] : {std::pair{'t', &c.ict_triangles}, {'u', &c.skin_triangles}})
    for (size_t t = 0; t < T->size(); ++t) {
      std::snprintf(buf, sizeof buf, "%c %zu %d %d %d\n", tag, t, (*T)[t].a, (*T)[t].b, (*T)[t].c);
      out += buf;
    }
  return out;
}

Image correspondence_picture(const IctCorrespondence& c, const std::vector<std::vector<int>>& skin_faces) {
  const Vec3 skin_tone(0.80, 0.60, 0.49), blue(0.25, 0.45, 0.85);
  std::vector<Image> tiles;
  for (const std::vector<Vec3>* skin : {&c.skin, &c.fitted})
    for (double yaw : {0.0, 90.0}) {
      RenderView view;
      view.yaw_deg = yaw;
      tiles.push_back(
          render_meshes({{skin, &skin_faces, skin_tone}, {&c.ict_aligned, &c.ict_faces, blue}}, 320, 400, view));
    }
  return tile_images(tiles, 4, Vec3(1, 1, 1));
}

std::vector<Vec3> skin_offsets(const IctCorrespondence& c, const std::vector<Vec3>& d) {
  const size_t nv = c.skin_to_ict.triangle.size();
  std::vector<Vec3> out(nv, Vec3::Zero());
  std::vector<std::vector<int>> next(nv);
  for (const Triangle& T : c.skin_triangles)
    for (auto [a, b] : {std::pair{T.a, T.b}, {T.b, T.c}, {T.c, T.a}}) {
      next[a].push_back(b);
      next[b].push_back(a);
    }
  std::vector<int> free;
  for (size_t v = 0; v < nv; ++v) {
    int t = c.skin_to_ict.triangle[v];
    if (t < 0) {
      free.push_back(static_cast<int>(v));
      continue;
    }
    const Triangle& T = c.ict_triangles[t];
    const Vec3& b = c.skin_to_ict.barycentric[v];
    out[v] = c.scale * c.rotation * (b[0] * d[T.a] + b[1] * d[T.b] + b[2] * d[T.c]);
  }
  // Vertices off the ICT skin (the lower neck, inside the ears) take the harmonic extension of
  // the rest (Gauss-Seidel sweeps of the neighbour mean), so the field has no seam where the
  // ICT skin stops.
  for (int sweep = 0; sweep < 200 && !free.empty(); ++sweep)
    for (int v : free) {
      Vec3 s = Vec3::Zero();
      for (int u : next[v]) s += out[u];
      if (!next[v].empty()) out[v] = s / static_cast<double>(next[v].size());
    }
  return out;
}

Result<std::vector<std::vector<Vec3>>> transfer_expressions(const IctFace& ict, const IctCorrespondence& c,
                                                            const std::vector<Vec3>& skin,
                                                            std::vector<std::vector<Vec3>>* direct) {
  const size_t nv = skin.size(), E = ict.expressions.size();
  if (nv != c.skin_to_ict.triangle.size())
    return fail("expression transfer: the skin is not the correspondence's topology");
  // The rims of the eye and mouth openings are pulled toward the correspondence's reading, so
  // that lids and lips that meet on the ICT face meet here too (gradients alone keep each lid's
  // shape but not where it ends against the other: 2.5 mm open after a blink without the pull).
  // Each shape holds the vertices that ICT's own offsets leave (under 0.01 mm), so it stays as
  // local as ICT's: one solve over every shape's region spread each one's residue thinly over
  // the whole face.
  std::vector<std::vector<int>> faces;
  for (const Triangle& t : c.skin_triangles) faces.push_back({t.a, t.b, t.c});
  const std::vector<double> pull = rim_pull(nv, opening_loops(skin, faces));
  const Eigen::Matrix3d& R = c.rotation;
  std::vector<std::vector<Vec3>> mapped(E), out(E);
  std::vector<Vec3> moved(ict.skin.V.size());
  for (size_t e = 0; e < E; ++e) {
    mapped[e] = skin_offsets(c, ict.expressions[e]);
    std::vector<char> held(nv, 1);
    for (size_t v = 0; v < nv; ++v) held[v] = mapped[e][v].norm() < 0.01;
    auto dt = DeformationTransfer::make(skin, c.skin_triangles, held, pull);
    if (!dt) return dt.error_with("expression transfer: " + ict.expression_names[e] + ": ");
    for (size_t v = 0; v < moved.size(); ++v) moved[v] = ict.skin.V[v] + ict.expressions[e][v];
    const auto G_ict = deformation_gradients(ict.skin.V, moved, c.ict_triangles);
    std::vector<Eigen::Matrix3d> G(c.skin_triangles.size(), Eigen::Matrix3d::Identity());
    for (size_t t = 0; t < G.size(); ++t)
      if (int u = c.ict_under_skin_triangle[t]; u >= 0) G[t] = R * G_ict[u] * R.transpose();
    out[e] = dt->displacement(G, mapped[e]);
  }
  if (direct) *direct = std::move(mapped);
  return out;
}

}  // namespace facesculpt
