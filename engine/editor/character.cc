#include "editor/character.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "editor/face_export.h"
#include "rigid_align.h"

namespace facesculpt {
namespace {

// The body's edges, each once (a < b).
std::vector<std::pair<int, int>> body_edges(const CharacterRig& rig) {
  std::vector<std::pair<int, int>> e;
  for (const auto& f : rig.body_faces)
    for (size_t k = 0; k < f.size(); ++k) {
      int a = f[k], b = f[(k + 1) % f.size()];
      e.push_back({std::min(a, b), std::max(a, b)});
    }
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  return e;
}

// The boundary of the face polygons: per vertex its neighbours along boundary edges (edges of one
// polygon only).
std::map<int, std::vector<int>> boundary_neighbours(const std::vector<std::vector<int>>& F) {
  std::map<std::pair<int, int>, int> uses;
  for (const auto& f : F)
    for (size_t k = 0; k < f.size(); ++k) {
      int a = f[k], b = f[(k + 1) % f.size()];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  std::map<int, std::vector<int>> next;
  for (const auto& [e, n] : uses)
    if (n == 1) {
      next[e.first].push_back(e.second);
      next[e.second].push_back(e.first);
    }
  return next;
}

// The face vertices a refined boundary puts between coarse vertices a and b (in order from a),
// or none: walk the boundary from a, through refined vertices only (index >= coarse), to b.
std::vector<int> seam_chain(const std::map<int, std::vector<int>>& boundary, int a, int b, int coarse) {
  const auto it = boundary.find(a);
  if (it == boundary.end()) return {};
  for (int first : it->second) {
    if (first == b) return {};
    std::vector<int> path;
    int prev = a, cur = first;
    while (cur >= coarse && path.size() < 64) {
      path.push_back(cur);
      const auto n = boundary.find(cur);
      if (n == boundary.end() || n->second.size() != 2) break;
      const int next = n->second[0] == prev ? n->second[1] : n->second[0];
      prev = cur;
      cur = next;
    }
    if (cur == b) return path;
  }
  return {};
}

// For each bone: is it the head or below it (the head's facial bones, jaw, eyes, tongue)?
std::vector<char> head_subtree(const CharacterRig& rig) {
  std::vector<char> in(rig.bones.size(), 0);
  for (size_t b = 0; b < rig.bones.size(); ++b)
    in[b] = rig.bones[b].name == "head" || (rig.bones[b].parent >= 0 && in[rig.bones[b].parent]);
  return in;
}

using Influences = std::map<int, double>;  // bone -> weight

std::pair<std::array<int, 4>, std::array<float, 4>> strongest_four(const Influences& in, int fallback) {
  std::vector<std::pair<double, int>> s;
  for (auto [b, w] : in)
    if (w > 0) s.push_back({w, b});
  std::sort(s.begin(), s.end(),
            [](auto& x, auto& y) { return x.first != y.first ? x.first > y.first : x.second < y.second; });
  std::array<int, 4> j{0, 0, 0, 0};
  std::array<float, 4> w{0, 0, 0, 0};
  if (s.empty()) {
    j[0] = fallback;
    w[0] = 1;
    return {j, w};
  }
  double total = 0;
  for (size_t k = 0; k < s.size() && k < 4; ++k) total += s[k].first;
  for (size_t k = 0; k < s.size() && k < 4; ++k) {
    j[k] = s[k].second;
    w[k] = static_cast<float>(s[k].first / total);
  }
  return {j, w};
}

// sRGB (0..1) to linear.
double linear(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }

}  // namespace

CharacterTopology character_topology(const Model& model, const std::vector<std::vector<int>>& face_F, int n) {
  const CharacterRig& rig = model.character;
  const int nb = static_cast<int>(rig.body.size()), nv0 = static_cast<int>(rig.face_body.size());
  std::vector<int> index(nb, -1);
  for (int i = 0; i < nv0; ++i) index[rig.face_body[i]] = i;
  CharacterTopology t;
  t.face_vertices = n;
  for (int b = 0; b < nb; ++b)
    if (index[b] < 0) {
      index[b] = n + static_cast<int>(t.body_vertex.size());
      t.body_vertex.push_back(b);
    }
  const int first_centre = n + static_cast<int>(t.body_vertex.size());
  t.F = face_F;
  const auto boundary = boundary_neighbours(face_F);
  for (const auto& f : rig.body_faces) {
    const bool all_face = std::all_of(f.begin(), f.end(), [&](int b) { return index[b] < nv0; });
    if (all_face) continue;  // the face has this polygon
    std::vector<int> p;
    for (size_t k = 0; k < f.size(); ++k) {
      const int a = index[f[k]], b = index[f[(k + 1) % f.size()]];
      p.push_back(a);
      if (a < nv0 && b < nv0)
        for (int c : seam_chain(boundary, a, b, nv0)) p.push_back(c);
    }
    if (p.size() == f.size()) {
      t.F.push_back(std::move(p));
      continue;
    }
    // A polygon whose side the face's refined boundary splits: a fan about its centre.
    const int c = first_centre + static_cast<int>(t.centre_of.size());
    for (size_t k = 0; k < p.size(); ++k) t.F.push_back({c, p[k], p[(k + 1) % p.size()]});
    t.centre_of.push_back(std::move(p));
  }
  return t;
}

void aligned_body(const CharacterRig& rig, const CharacterLabels& labels, std::vector<Vec3>* V, std::vector<Vec3>* J) {
  shaped_body(rig, macro_weights(rig, labels), V, J);
  Eigen::Matrix3d R;
  Vec3 tr;
  rigid_align(gather(*V, rig.face_body), gather(rig.body, rig.face_body), &R, &tr);
  for (Vec3& v : *V) v = R * v + tr;
  for (Vec3& j : *J) j = R * j + tr;
}

BodyField::BodyField(const CharacterRig& rig) {
  const int nb = static_cast<int>(rig.body.size());
  std::vector<char> is_face(nb, 0);
  for (int b : rig.face_body) is_face[b] = 1;
  // The face reaches down to the base of the neck (the neck01 joint, 7 mm below the crop on the
  // default corpus), so the field fades out over the shoulders: zero from 60 mm below the
  // clavicles' heads (docs/design.md#character-seam).
  double lowest_face = 1e300;
  for (int b : rig.face_body) lowest_face = std::min(lowest_face, rig.body[b].y());
  const int neck = bone_index(rig, "neck01");
  neck_base_y_ = neck >= 0 ? rig.joints[rig.bones[neck].head].y() : lowest_face;
  fade_end_y_ = neck_base_y_ - 70;
  for (const char* c : {"clavicle.L", "clavicle.R"})
    if (int b = bone_index(rig, c); b >= 0) fade_end_y_ = std::min(fade_end_y_, rig.joints[rig.bones[b].head].y() - 60);
  slot_.assign(nb, -1);
  int nf = 0;
  for (int b = 0; b < nb; ++b)
    if (!is_face[b] && rig.body[b].y() >= fade_end_y_) slot_[b] = nf++;
  // Fourth order: minimize |L^2 d|^2 over the free vertices, L the uniform Laplacian of the whole
  // body, (L^2^T L^2)_ff d_f = -(L^2^T L^2)_fc d_c. Its rows reach four rings, so the field meets
  // the face with the face's slope and curvature as well as its values (docs/design.md#character-seam:
  // a harmonic field leaves a crease at the seam, a biharmonic one a slight one).
  std::vector<std::vector<int>> ring(nb);
  for (auto [a, b] : body_edges(rig)) {
    ring[a].push_back(b);
    ring[b].push_back(a);
  }
  std::vector<Eigen::Triplet<double>> Lt;
  for (int v = 0; v < nb; ++v) {
    if (ring[v].empty()) continue;
    Lt.push_back({v, v, 1.0});
    for (int n : ring[v]) Lt.push_back({v, n, -1.0 / ring[v].size()});
  }
  Eigen::SparseMatrix<double> L(nb, nb);
  L.setFromTriplets(Lt.begin(), Lt.end());
  const Eigen::SparseMatrix<double> L2 = L * L;
  const Eigen::SparseMatrix<double> Q = Eigen::SparseMatrix<double>(L2.transpose()) * L2;
  std::vector<Eigen::Triplet<double>> A, C;
  for (int k = 0; k < Q.outerSize(); ++k)
    for (Eigen::SparseMatrix<double>::InnerIterator it(Q, k); it; ++it) {
      const int i = static_cast<int>(it.row()), j = static_cast<int>(it.col());
      if (slot_[i] < 0) continue;
      if (slot_[j] >= 0) A.push_back({slot_[i], slot_[j], it.value()});
      else C.push_back({slot_[i], j, -it.value()});
    }
  for (int i = 0; i < nf; ++i) A.push_back({i, i, 1e-9});  // a piece with no fixed vertex stays at zero
  Eigen::SparseMatrix<double> M(nf, nf);
  M.setFromTriplets(A.begin(), A.end());
  coupling_.resize(nf, nb);
  coupling_.setFromTriplets(C.begin(), C.end());
  solver_ = std::make_shared<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>>(M);
  aligned_body(rig, rig.mean, &mean_V_, &mean_J_);
  for (const Vec3& joint : rig.joints) {
    std::vector<std::pair<double, int>> near;
    for (int b = 0; b < nb; ++b) near.push_back({(rig.body[b] - joint).squaredNorm(), b});
    std::partial_sort(near.begin(), near.begin() + 4, near.end());
    std::array<std::pair<int, double>, 4> w;
    double total = 0;
    for (int k = 0; k < 4; ++k) total += w[k].second = 1 / (std::sqrt(near[k].first) + 1e-3);
    for (int k = 0; k < 4; ++k) w[k] = {near[k].second, w[k].second / total};
    joint_near_.push_back(w);
  }
}

Vec3 BodyField::joint_offset(int joint, const std::vector<Vec3>& d) const {
  Vec3 o = Vec3::Zero();
  for (auto [b, w] : joint_near_[joint]) o += w * d[b];
  return o;
}

std::vector<Vec3> BodyField::extend(const std::vector<Vec3>& fixed_offset) const {
  const int nb = static_cast<int>(slot_.size());
  Eigen::MatrixX3d fixed = Eigen::MatrixX3d::Zero(nb, 3);
  for (int b = 0; b < nb; ++b)
    if (slot_[b] < 0) fixed.row(b) = fixed_offset[b].transpose();
  const Eigen::MatrixX3d x = solver_->solve(coupling_ * fixed);
  std::vector<Vec3> d(nb, Vec3::Zero());
  for (int b = 0; b < nb; ++b) d[b] = slot_[b] < 0 ? fixed_offset[b] : Vec3(x.row(slot_[b]).transpose());
  return d;
}

CharacterLabels character_labels(const Model& model, const Editor& editor, const std::string& step) {
  auto slider = [&](const std::string& name) { return editor.slider(name) + (name == step ? 1.0 : 0.0); };
  CharacterLabels l = model.character.mean;
  l.age += slider("age");
  l.bmi += slider("bmi");
  l.gender += slider("gender");
  // An ethnicity's slider at 1 is that ethnicity alone (its direction is its group's mean face
  // minus the mean): the mix moves from the mean towards it, its sum staying 1.
  const char* eth[3] = {"african", "asian", "caucasian"};
  const std::array<double, 3> mean = l.ethnic;
  for (int e = 0; e < 3; ++e) {
    const double s = slider(eth[e]);
    for (int k = 0; k < 3; ++k) l.ethnic[k] += s * ((k == e ? 1.0 : 0.0) - mean[k]);
  }
  return l;
}

CharacterPose character_pose(const Model& model, const BodyField& field, const CharacterTopology& t,
                             const std::vector<Vec3>& face, const CharacterLabels& labels, const Vec3& jaw_joint,
                             const std::array<Vec3, 2>& eye_centre) {
  const CharacterRig& rig = model.character;
  const size_t nv0 = rig.face_body.size();
  const std::vector<Vec3>& V = field.mean_body();
  std::vector<Vec3> Vl, Jl;
  aligned_body(rig, labels, &Vl, &Jl);
  // Offsets from the mean face's body: the face's on the face, the labels' body below the fade;
  // between them the field blends the two (docs/design.md#character-seam).
  std::vector<Vec3> offset(V.size(), Vec3::Zero());
  for (size_t b = 0; b < V.size(); ++b) offset[b] = Vl[b] - V[b];
  for (size_t i = 0; i < nv0; ++i) offset[rig.face_body[i]] = face[i] - V[rig.face_body[i]];
  CharacterPose pose;
  pose.body_offset = field.extend(offset);
  pose.V.reserve(t.vertex_count());
  pose.V.insert(pose.V.end(), face.begin(), face.begin() + t.face_vertices);
  for (int b : t.body_vertex) pose.V.push_back(V[b] + pose.body_offset[b]);
  append_centres(t, &pose.V);
  // Joints follow the field where they are; the jaw and the eyes are where the face puts them.
  pose.bone_head.resize(rig.bones.size());
  for (size_t b = 0; b < rig.bones.size(); ++b) {
    const int j = rig.bones[b].head;
    pose.bone_head[b] = field.mean_joints()[j] + field.joint_offset(j, pose.body_offset);
  }
  if (int jaw = bone_index(rig, "jaw"); jaw >= 0) pose.bone_head[jaw] = jaw_joint;
  if (int e = bone_index(rig, "eye.L"); e >= 0) pose.bone_head[e] = eye_centre[0];
  if (int e = bone_index(rig, "eye.R"); e >= 0) pose.bone_head[e] = eye_centre[1];
  return pose;
}

CharacterSkin character_skin(const Model& model, const CharacterTopology& t, const std::vector<double>& jaw_weight) {
  const CharacterRig& rig = model.character;
  const int nv0 = static_cast<int>(rig.face_body.size());
  std::vector<Influences> body(rig.body.size());
  for (size_t b = 0; b < rig.bones.size(); ++b)
    for (size_t k = 0; k < rig.weights[b].vertex.size(); ++k)
      body[rig.weights[b].vertex[k]][b] += rig.weights[b].weight[k];
  const std::vector<char> in_head = head_subtree(rig);
  const int jaw = bone_index(rig, "jaw"), head = bone_index(rig, "head");
  // A face vertex's weights: MakeHuman's outside the head; its head part h split by the model's
  // jaw weight j: h j on the jaw, h (1 - j) on the head.
  auto face_weights = [&](int body_vertex, double j) {
    Influences out;
    double h = 0;
    for (auto [b, w] : body[body_vertex]) {
      if (in_head[b]) h += w;
      else out[b] += w;
    }
    if (jaw >= 0 && head >= 0) {
      out[jaw] += h * std::clamp(j, 0.0, 1.0);
      out[head] += h * (1 - std::clamp(j, 0.0, 1.0));
    }
    return out;
  };
  // A refined face vertex takes the body weights of the nearest coarse vertex (on the mean face),
  // found in a grid of 8 mm cells around it.
  std::vector<int> coarse(t.face_vertices);
  constexpr double kCell = 8.0;
  auto cell = [&](const Vec3& p) {
    return std::array<long, 3>{long(std::floor(p.x() / kCell)), long(std::floor(p.y() / kCell)),
                               long(std::floor(p.z() / kCell))};
  };
  std::map<std::array<long, 3>, std::vector<int>> grid;
  for (int c = 0; c < nv0; ++c) grid[cell(model.mean_face[c])].push_back(c);
  for (int i = 0; i < t.face_vertices; ++i) {
    coarse[i] = i < nv0 ? i : 0;
    if (i < nv0) continue;
    double best = 1e300;
    const auto k = cell(model.mean_face[i]);
    for (int r = 1; best == 1e300; ++r)  // widen until a coarse vertex is found
      for (long x = k[0] - r; x <= k[0] + r; ++x)
        for (long y = k[1] - r; y <= k[1] + r; ++y)
          for (long z = k[2] - r; z <= k[2] + r; ++z) {
            const auto it = grid.find({x, y, z});
            if (it == grid.end()) continue;
            for (int c : it->second) {
              const double d = (model.mean_face[i] - model.mean_face[c]).squaredNorm();
              if (d < best) best = d, coarse[i] = c;
            }
          }
  }
  std::vector<Influences> all;
  all.reserve(t.vertex_count());
  for (int i = 0; i < t.face_vertices; ++i)
    all.push_back(face_weights(rig.face_body[coarse[i]], i < static_cast<int>(jaw_weight.size()) ? jaw_weight[i] : 0));
  for (int b : t.body_vertex) all.push_back(body[b]);
  for (const auto& p : t.centre_of) {
    Influences c;
    for (int v : p)
      for (auto [b, w] : all[v]) c[b] += w / static_cast<double>(p.size());
    all.push_back(std::move(c));
  }
  CharacterSkin skin;
  for (const Influences& in : all) {
    auto [j, w] = strongest_four(in, std::max(head, 0));
    skin.joint.push_back(j);
    skin.weight.push_back(w);
  }
  return skin;
}

std::vector<Vec2> character_uv(const Model& model, const CharacterTopology& t) {
  const CharacterRig& rig = model.character;
  std::vector<Vec2> uv;
  uv.reserve(t.vertex_count());
  const bool face_uv = model.uv.size() == model.mean_face.size();
  for (int i = 0; i < t.face_vertices; ++i)
    uv.push_back(face_uv                                      ? model.uv[i]
                 : i < static_cast<int>(rig.face_body.size()) ? rig.body_uv[rig.face_body[i]]
                                                              : Vec2::Zero());
  for (int b : t.body_vertex) uv.push_back(rig.body_uv[b]);
  append_centres(t, &uv);
  return uv;
}

std::vector<Vec3> eye_proxy_positions(const Model& model, const ExportedHead& head, std::vector<int>* joint) {
  const EyeProxy& e = model.character.eyes;
  const int left = bone_index(model.character, "eye.L"), right = bone_index(model.character, "eye.R");
  std::vector<Vec3> V;
  joint->clear();
  for (size_t k = 0; k < e.helper.size(); ++k) {
    for (const PlacedHelper& h : head.helpers)
      if (h.name == e.helper[k]) V.push_back(h.V[e.local[k]]);
    joint->push_back(e.helper[k] == "eye_l" ? left : right);
  }
  return V;
}

Vec3 skin_colour(const CharacterLabels& labels) {
  // Base skin tones (sRGB) of MakeHuman's three ethnic skins, mixed in linear light by the same
  // normalized ethnic weights that mix the macro targets.
  const double tone[3][3] = {{0.36, 0.23, 0.16}, {0.87, 0.71, 0.56}, {0.92, 0.76, 0.67}};
  const std::array<double, 3> w = ethnic_mix(labels);
  Vec3 c = Vec3::Zero();
  for (int e = 0; e < 3; ++e)
    for (int k = 0; k < 3; ++k) c[k] += w[e] * linear(tone[e][k]);
  return c;
}

}  // namespace facesculpt
