#include "corpus/skin_landmarks.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace facesculpt {
namespace {

constexpr double kMidlineMm = 1.5;

// The outer midline profile, top to bottom: midline vertices not hidden behind another
// midline vertex at nearly the same height.
std::vector<int> outer_profile(const Mesh& m) {
  std::vector<int> mid;
  for (size_t v = 0; v < m.V.size(); ++v)
    if (std::abs(m.V[v].x()) < kMidlineMm) mid.push_back(static_cast<int>(v));
  std::vector<int> outer;
  for (int v : mid) {
    bool hidden = false;
    for (int u : mid) hidden = hidden || (std::abs(m.V[u].y() - m.V[v].y()) < 2.0 && m.V[u].z() > m.V[v].z() + 3.0);
    if (!hidden) outer.push_back(v);
  }
  std::sort(outer.begin(), outer.end(), [&](int a, int b) { return m.V[a].y() > m.V[b].y(); });
  return outer;
}

// Walks down the profile from position `from` and returns the position of the first local
// extremum of z (a minimum if `minimum`), confirmed once z has turned back by `tol` mm.
int walk_to_extremum(const Mesh& m, const std::vector<int>& prof, int from, bool minimum, double tol = 0.6) {
  int best = from;
  auto better = [&](int a, int b) {
    return minimum ? m.V[prof[a]].z() < m.V[prof[b]].z() : m.V[prof[a]].z() > m.V[prof[b]].z();
  };
  for (int k = from + 1; k < static_cast<int>(prof.size()); ++k) {
    if (better(k, best)) best = k;
    double turn = minimum ? m.V[prof[k]].z() - m.V[prof[best]].z() : m.V[prof[best]].z() - m.V[prof[k]].z();
    if (turn > tol) break;
  }
  return best;
}

// The most forward vertex within `radius` (in x, y) of (x, y) among forward-facing vertices.
int front_most_near(const Mesh& m, const std::vector<Vec3>& N, double x, double y, double radius) {
  int best = -1;
  for (size_t v = 0; v < m.V.size(); ++v) {
    if (N[v].z() < 0.2) continue;
    double dx = m.V[v].x() - x, dy = m.V[v].y() - y;
    if (dx * dx + dy * dy > radius * radius) continue;
    if (best < 0 || m.V[v].z() > m.V[best].z()) best = static_cast<int>(v);
  }
  return best;
}

}  // namespace

int landmark_vertex(const std::vector<Landmark>& landmarks, const std::string& name) {
  for (const Landmark& l : landmarks)
    if (l.name == name) return l.vertex;
  return -1;
}

Result<std::vector<Landmark>> find_skin_landmarks(const Mesh& m) {
  const std::vector<int> prof = outer_profile(m);
  if (prof.size() < 20) return fail("landmarks: too few midline vertices (is the face centred at x = 0?)");
  const auto z = [&](int k) { return m.V[prof[k]].z(); };
  const auto y = [&](int k) { return m.V[prof[k]].y(); };
  int prn = 0;
  for (int k = 0; k < static_cast<int>(prof.size()); ++k)
    if (z(k) > z(prn)) prn = k;
  // Above the nose tip: the deepest point of the nose root, then the brow above it.
  int nasion = -1, glabella = -1;
  for (int k = 0; k < prn; ++k)
    if (y(k) > y(prn) + 10 && y(k) < y(prn) + 60 && (nasion < 0 || z(k) < z(nasion))) nasion = k;
  if (nasion < 0) return fail("landmarks: no nasion above the nose tip");
  for (int k = 0; k < nasion; ++k)
    if (y(k) < y(nasion) + 40 && (glabella < 0 || z(k) > z(glabella))) glabella = k;
  if (glabella < 0) return fail("landmarks: no glabella above the nasion");
  // Below it the profile alternates: subnasale (in), upper lip (out), stomion (in), lower lip
  // (out), labiomental fold (in), chin (out).
  int sn = walk_to_extremum(m, prof, prn, true);
  int ls = walk_to_extremum(m, prof, sn, false);
  int sto = walk_to_extremum(m, prof, ls, true);
  int li = walk_to_extremum(m, prof, sto, false);
  int sl = walk_to_extremum(m, prof, li, true);
  int pog = walk_to_extremum(m, prof, sl, false, 1.0);
  if (!(prn < sn && sn < ls && ls < sto && sto < li && li < sl && sl < pog))
    return fail("landmarks: the midline profile below the nose does not show lips and chin");
  int me = -1;  // lowest point of the chin: support point in the down-and-forward direction
  for (int k = pog + 1; k < static_cast<int>(prof.size()); ++k)
    if (me < 0 || z(k) - y(k) > z(me) - y(me)) me = k;
  if (me < 0) return fail("landmarks: nothing below the chin (crop too tight?)");
  auto closest_in_y = [&](double target) {
    int best = 0;
    for (int k = 0; k < static_cast<int>(prof.size()); ++k)
      if (std::abs(y(k) - target) < std::abs(y(best) - target)) best = k;
    return best;
  };
  int rhinion = closest_in_y(y(nasion) - 0.35 * (y(nasion) - y(prn)));
  int philtrum = closest_in_y(0.5 * (y(sn) + y(ls)));

  std::vector<Landmark> L = {
      {"vertex", prof[0]},
      {"glabella", prof[glabella]},
      {"nasion", prof[nasion]},
      {"rhinion", prof[rhinion]},
      {"nose_tip", prof[prn]},
      {"subnasale", prof[sn]},
      {"mid_philtrum", prof[philtrum]},
      {"upper_lip", prof[ls]},
      {"stomion", prof[sto]},
      {"lower_lip", prof[li]},
      {"sublabiale", prof[sl]},
      {"pogonion", prof[pog]},
      {"menton", prof[me]},
  };

  // Openings: the two eyes beside the nasion, the mouth between the lips.
  const auto loops = boundary_loops(m.F);
  int eye[2] = {-1, -1}, mouth = -1;
  std::vector<Vec3> centre(loops.size());
  for (size_t i = 0; i < loops.size(); ++i) {
    Vec3 c = Vec3::Zero();
    for (int v : loops[i]) c += m.V[v];
    centre[i] = c / loops[i].size();
    const Vec3& q = centre[i];
    if (std::abs(q.x()) > 15 && std::abs(q.x()) < 60 && q.y() > y(prn) && q.y() < y(glabella) + 5) {
      int side = q.x() > 0 ? 0 : 1;
      if (eye[side] < 0 || loops[i].size() > loops[eye[side]].size()) eye[side] = static_cast<int>(i);
    }
    if (std::abs(q.x()) < 5 && q.y() < y(ls) && q.y() > y(li) && (mouth < 0 || loops[i].size() > loops[mouth].size()))
      mouth = static_cast<int>(i);
  }
  if (eye[0] < 0 || eye[1] < 0) return fail("landmarks: the eye openings were not found");
  if (mouth < 0) return fail("landmarks: the mouth opening was not found");
  const std::vector<Vec3> N = vertex_normals(m.V, m.F);
  const char* sfx[2] = {"_l", "_r"};
  for (int s = 0; s < 2; ++s) {
    int inner = -1, outer = -1;
    for (int v : loops[eye[s]]) {
      if (inner < 0 || std::abs(m.V[v].x()) < std::abs(m.V[inner].x())) inner = v;
      if (outer < 0 || std::abs(m.V[v].x()) > std::abs(m.V[outer].x())) outer = v;
    }
    Vec3 c = 0.5 * (m.V[inner] + m.V[outer]);
    double width = std::abs(m.V[outer].x() - m.V[inner].x());
    int supra = -1;
    for (size_t v = 0; v < m.V.size(); ++v) {
      const Vec3& p = m.V[v];
      if (std::abs(p.x() - c.x()) < 4 && p.y() > c.y() + 8 && p.y() < c.y() + 25 && N[v].z() > 0.3 &&
          (supra < 0 || p.z() > m.V[supra].z()))
        supra = static_cast<int>(v);
    }
    int infra = front_most_near(m, N, c.x(), c.y() - 0.4 * width, 4);
    int zyg = front_most_near(m, N, m.V[outer].x(), c.y() - 0.7 * width, 5);
    int corner = -1;
    for (int v : loops[mouth])
      if ((m.V[v].x() > 0) == (s == 0) && (corner < 0 || std::abs(m.V[v].x()) > std::abs(m.V[corner].x()))) corner = v;
    if (supra < 0 || infra < 0 || zyg < 0 || corner < 0)
      return fail(std::string("landmarks: the orbit or mouth corner on side ") + sfx[s] + " was not found");
    L.push_back({std::string("eye_inner") + sfx[s], inner});
    L.push_back({std::string("eye_outer") + sfx[s], outer});
    L.push_back({std::string("supraorbital") + sfx[s], supra});
    L.push_back({std::string("infraorbital") + sfx[s], infra});
    L.push_back({std::string("zygomatic") + sfx[s], zyg});
    L.push_back({std::string("mouth_corner") + sfx[s], corner});
  }
  return L;
}

}  // namespace facesculpt
