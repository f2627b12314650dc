#include "corpus/bone_template.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "bvh.h"
#include "corpus/closed_skin.h"
#include "grid_key.h"
#include "obj_io.h"
#include "parallel_for.h"

namespace facesculpt {
namespace {

// ArtiSynth (x, y, z) with +Z up and the face toward -Y -> MakeHuman (x, z, -y): a proper
// rotation (determinant +1), so winding and handedness are kept.
Vec3 artisynth_to_makehuman(const Vec3& p) { return {p.x(), p.z(), -p.y()}; }

constexpr double kClearanceMm = 2.0;       // registration keeps bone this far behind the skin
constexpr double kClearanceWeight = 0.15;  // per probe vertex, against 1 per landmark (mm)
constexpr double kPushMm = 1.5;            // final smooth push keeps at least this much

Mesh append(const Mesh& a, const Mesh& b) {
  Mesh m = a;
  int off = static_cast<int>(a.V.size());
  m.V.insert(m.V.end(), b.V.begin(), b.V.end());
  for (auto f : b.F) {
    for (int& v : f) v += off;
    m.F.push_back(std::move(f));
  }
  return m;
}

// The registration's parameters: the whole set of bones gets x' = R_x(pitch) diag(exp(log_scale))
// (x - pivot) + pivot + (0, ty, tz); the jaw then also turns about its condyles by jaw_pitch and
// shifts by (0, jaw_ty, jaw_tz) (the mouth stays closed, within a few mm of the CT's occlusion).
struct Pose {
  static constexpr int kParams = 9;
  Eigen::Matrix<double, kParams, 1> p = Eigen::Matrix<double, kParams, 1>::Zero();
  double& operator[](int i) { return p[i]; }
  Vec3 apply(const Vec3& x, const Vec3& pivot, bool jaw, const Vec3& condyles) const {
    Vec3 y = x;
    if (jaw) y = Eigen::AngleAxisd(p[6], Vec3::UnitX()) * (y - condyles) + condyles + Vec3(0, p[7], p[8]);
    Vec3 s = p.segment<3>(3).array().exp();
    return Eigen::AngleAxisd(p[0], Vec3::UnitX()) * (s.asDiagonal() * (y - pivot)) + pivot + Vec3(0, p[1], p[2]);
  }
  // Plausible range: 15 degrees and 25 mm for the bones, 20% per axis, and for the jaw
  // 6 degrees and 6 mm.
  void clamp() {
    const double lim[kParams] = {0.26, 25, 25, 0.2, 0.2, 0.2, 0.1, 6, 6};
    for (int i = 0; i < kParams; ++i) p[i] = std::clamp(p[i], -lim[i], lim[i]);
  }
};

// Keeps only the edge-connected pieces of `m` with at least `min_vertices` vertices.
void keep_large_pieces(Mesh* m, int min_vertices) {
  Mesh rest = *m, kept;
  while (!rest.F.empty()) {
    std::vector<int> comp = largest_component(rest);
    if (static_cast<int>(comp.size()) < min_vertices) break;
    std::vector<int> remap;
    kept = append(kept, submesh(rest, comp, &remap));
    std::vector<int> others;
    for (size_t v = 0; v < rest.V.size(); ++v)
      if (remap[v] < 0) others.push_back(static_cast<int>(v));
    rest = submesh(rest, others);
  }
  *m = std::move(kept);
}

// The odedstein skull (+Y up, face toward +Z, unknown units) fitted to `target` by a similarity
// transform: bounding-box start, then ICP on the closest points, trimmed to pairs closer than a
// shrinking threshold. Returns the RMS distance of the kept pairs.
double fit_similarity_icp(std::vector<Vec3>* P, const TriangleBvh& target) {
  Vec3 plo, phi, tlo, thi;
  bounds(*P, &plo, &phi);
  bounds(target.vertices(), &tlo, &thi);
  const double s0 = (thi.y() - tlo.y()) / (phi.y() - plo.y());
  for (Vec3& p : *P) {
    p = (p - Vec3((plo.x() + phi.x()) / 2, plo.y(), plo.z())) * s0;
    p += Vec3((tlo.x() + thi.x()) / 2, tlo.y(), tlo.z());
  }
  double rms = 0;
  for (double tau : {20.0, 12.0, 8.0, 5.0, 3.0}) {
    for (int it = 0; it < 8; ++it) {
      std::vector<int> keep;
      std::vector<Vec3> q;
      for (size_t i = 0; i < P->size(); ++i) {
        ClosestPoint c = target.closest((*P)[i]);
        if (c.distance < tau) {
          keep.push_back(static_cast<int>(i));
          q.push_back(c.point);
        }
      }
      if (keep.size() < 100) break;
      Eigen::Matrix3Xd A(3, keep.size()), B(3, keep.size());
      rms = 0;
      for (size_t k = 0; k < keep.size(); ++k) {
        A.col(k) = (*P)[keep[k]];
        B.col(k) = q[k];
        rms += (A.col(k) - B.col(k)).squaredNorm();
      }
      rms = std::sqrt(rms / keep.size());
      Eigen::Matrix4d T = Eigen::umeyama(A, B, true);
      for (Vec3& p : *P) p = T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>();
    }
  }
  return rms;
}

}  // namespace

double soft_tissue_depth(const TriangleBvh& bone, const Vec3& s, const Vec3& n, Vec3* closest) {
  ClosestPoint c = bone.closest(s);
  if (closest) *closest = c.point;
  return (s - c.point).dot(n) >= 0 ? c.distance : -c.distance;
}

int push_behind_skin(std::vector<Vec3>* bone, const ClosedSkin& skin, double min_depth_mm) {
  std::vector<Vec3>& W = *bone;
  constexpr double kSigma = 6.0, kReach = 20.0;  // mm
  int first_count = 0;
  for (int round = 0; round < 10; ++round) {
    std::vector<int> bad;
    std::vector<Vec3> push;
    for (size_t v = 0; v < W.size(); ++v) {
      Vec3 n;
      double d = skin.signed_depth(W[v], &n);
      if (d < min_depth_mm) {
        bad.push_back(static_cast<int>(v));
        push.push_back(-n * (min_depth_mm + 0.5 - d));
      }
    }
    if (round == 0) first_count = static_cast<int>(bad.size());
    if (bad.empty()) break;
    // Offenders by grid cell, so each vertex only looks at offenders within reach.
    std::unordered_map<int64_t, std::vector<int>> grid;
    for (size_t k = 0; k < bad.size(); ++k) grid[grid_key(W[bad[k]], kReach)].push_back(static_cast<int>(k));
    const double inv2s2 = 1.0 / (2 * kSigma * kSigma);
    std::vector<Vec3> moved = W;
    for (size_t v = 0; v < W.size(); ++v) {
      Vec3 sum = Vec3::Zero();
      double wsum = 0;
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            auto it = grid.find(grid_key(W[v], kReach, dx, dy, dz));
            if (it == grid.end()) continue;
            for (int k : it->second) {
              double d2 = (W[v] - W[bad[k]]).squaredNorm();
              if (d2 > kReach * kReach) continue;
              double w = std::exp(-d2 * inv2s2);
              sum += w * push[k];
              wsum += w;
            }
          }
      if (wsum > 0) moved[v] += sum / std::max(1.0, wsum);
    }
    W = std::move(moved);
  }
  return first_count;
}

void bone_soup(const Mesh& skull, const Mesh& jaw, std::vector<Vec3>* V, std::vector<Triangle>* T) {
  *V = skull.V;
  V->insert(V->end(), jaw.V.begin(), jaw.V.end());
  *T = triangulate(skull.F);
  const int off = static_cast<int>(skull.V.size());
  for (Triangle t : triangulate(jaw.F)) T->push_back({t.a + off, t.b + off, t.c + off});
}

Result<BoneTemplate> load_artisynth_bones(const std::filesystem::path& data_dir) {
  const auto dir = data_dir / "bones/artisynth";
  auto cranium = read_obj(dir / "cranium.obj");
  if (!cranium) return fail(cranium.error());
  auto maxilla = read_obj(dir / "maxilla.obj");
  if (!maxilla) return fail(maxilla.error());
  auto jaw = read_obj(dir / "jaw.obj");
  if (!jaw) return fail(jaw.error());
  const auto other_path = data_dir / "bones/odedstein/skull_low_resolution.obj";
  auto other = read_obj(other_path);
  if (!other) return fail(other.error());
  for (Mesh* m : {&*cranium, &*maxilla, &*jaw}) {
    if (m->F.empty()) return fail(dir.string() + ": a bone mesh has no faces");
    for (Vec3& v : m->V) v = artisynth_to_makehuman(v);
  }
  if (other->F.empty()) return fail(other_path.string() + ": no faces");

  // The upper teeth are separate small pieces of the maxilla mesh (under 300 vertices each;
  // the bones proper have 400 and more). They are dropped: the skin-thickness constraints are
  // about bone, and the CT's incisors stand further forward than the MakeHuman lips allow.
  keep_large_pieces(&*maxilla, 300);
  BoneTemplate b;
  b.skull = append(*cranium, *maxilla);
  b.cranium_vertices = static_cast<int>(cranium->V.size());
  b.maxilla_vertices = static_cast<int>(maxilla->V.size());
  b.jaw = std::move(*jaw);

  // Completion: the odedstein skull's faces that lie away from every ArtiSynth surface, above
  // the maxilla's floor of the orbits and in the front half: the frontal and nasal bones.
  std::vector<Vec3> SV;
  std::vector<Triangle> ST;
  bone_soup(b.skull, b.jaw, &SV, &ST);
  TriangleBvh art(SV, ST);
  b.completion_icp_rms_mm = fit_similarity_icp(&other->V, art);
  Vec3 mlo, mhi, clo, chi;
  bounds(maxilla->V, &mlo, &mhi);
  bounds(cranium->V, &clo, &chi);
  const double y_floor = mhi.y() - 0.5 * (mhi.y() - mlo.y());
  const double z_front = 0.5 * (clo.z() + chi.z());
  std::vector<char> far(other->V.size());
  for (size_t v = 0; v < other->V.size(); ++v) {
    const Vec3& p = other->V[v];
    far[v] = p.y() > y_floor && p.z() > z_front && art.closest(p).distance > 3.0;
  }
  std::vector<int> keep;
  for (size_t v = 0; v < far.size(); ++v)
    if (far[v]) keep.push_back(static_cast<int>(v));
  // Drop slivers: keep only pieces of at least 30 vertices.
  Mesh kept = submesh(*other, keep);
  keep_large_pieces(&kept, 30);
  if (kept.F.empty()) return fail(other_path.string() + ": no frontal region found to complete the skull");
  b.frontal_vertices = static_cast<int>(kept.V.size());
  b.skull = append(b.skull, kept);
  return b;
}

Result<BoneRegistration> register_bones(BoneTemplate* bones, const Mesh& skin, std::vector<Landmark>* landmarks,
                                        const std::map<std::string, double>& published, double rbf_sigma_mm,
                                        int threads) {
  std::vector<Vec3> V0;
  std::vector<Triangle> T;
  bone_soup(bones->skull, bones->jaw, &V0, &T);
  const int nskull = static_cast<int>(bones->skull.V.size());

  // Initial placement: the vault 6 mm under the top of the scalp, the brow 5.5 mm behind the
  // skin glabella, centred left-right.
  Vec3 slo, shi, blo, bhi;
  bounds(skin.V, &slo, &shi);
  bounds(V0, &blo, &bhi);
  const int g = landmark_vertex(*landmarks, "glabella");
  if (g < 0) return fail("registration: the skin has no glabella landmark");
  Vec3 shift(-(blo.x() + bhi.x()) / 2, (shi.y() - 6) - bhi.y(), 0);
  // Brow: where a ray along the midline at the glabella's height first meets the skull.
  const double gy = skin.V[g].y() - shift.y();
  const double front = 1000 - TriangleBvh(V0, T).first_hit(Vec3(0, gy, 1000), Vec3(0, 0, -1), 0);
  if (front > 999) return fail("registration: no skull surface at the height of the glabella");
  shift.z() = (skin.V[g].z() - 5.5) - front;
  for (Vec3& v : V0) v += shift;
  Vec3 pivot = Vec3::Zero();
  for (const Vec3& v : V0) pivot += v;
  pivot /= V0.size();
  // Condyles: the mean of the jaw's top 2% of vertices (both condyle heads).
  Vec3 condyles = Vec3::Zero();
  {
    std::vector<double> ys;
    for (size_t v = nskull; v < V0.size(); ++v) ys.push_back(V0[v].y());
    std::sort(ys.begin(), ys.end());
    double cut = ys[ys.size() * 98 / 100];
    int n = 0;
    for (size_t v = nskull; v < V0.size(); ++v)
      if (V0[v].y() >= cut) {
        condyles += V0[v];
        ++n;
      }
    condyles /= n;
  }

  // Bone-defined landmarks, located on the initially placed bones: gonion (jaw angle, the
  // support point down and back) and zygion (widest point of the zygomatic arches).
  auto skin_over = [&](const Vec3& b, int side) {
    int best = -1;
    for (size_t v = 0; v < skin.V.size(); ++v) {
      if ((skin.V[v].x() > 0) != (side == 0)) continue;
      if (best < 0 || (skin.V[v] - b).squaredNorm() < (skin.V[best] - b).squaredNorm()) best = static_cast<int>(v);
    }
    return best;
  };
  const char* sfx[2] = {"_l", "_r"};
  const int eye_l = landmark_vertex(*landmarks, "eye_outer_l");
  const double eye_y = eye_l >= 0 ? skin.V[eye_l].y() : skin.V[g].y() - 15;
  for (int s = 0; s < 2; ++s) {
    int gon = -1, zyg = -1;
    for (size_t v = nskull; v < V0.size(); ++v) {
      const Vec3& p = V0[v];
      if ((p.x() > 0) != (s == 0) || std::abs(p.x()) < 25) continue;
      if (gon < 0 || p.y() + p.z() < V0[gon].y() + V0[gon].z()) gon = static_cast<int>(v);
    }
    for (int v = bones->cranium_vertices; v < nskull; ++v) {
      const Vec3& p = V0[v];
      if ((p.x() > 0) != (s == 0) || p.y() > eye_y || p.y() < eye_y - 35) continue;
      if (zyg < 0 || std::abs(p.x()) > std::abs(V0[zyg].x())) zyg = v;
    }
    if (gon < 0 || zyg < 0) return fail("registration: the jaw angle or zygomatic arch was not found");
    landmarks->push_back({std::string("gonion") + sfx[s], skin_over(V0[gon], s)});
    landmarks->push_back({std::string("zygion") + sfx[s], skin_over(V0[zyg], s)});
  }

  // Besides the landmark depths, every 8th bone vertex must stay at least kClearanceMm behind
  // the skin (depth measured along the skin normal at the closest skin point); the landmarks
  // alone leave the vault free to poke through the scalp.
  const TriangleBvh skin_bvh(skin.V, triangulate(skin.F));
  const std::vector<Vec3> skin_n = vertex_normals(skin.V, skin.F);
  auto depth_below_skin = [&](const Vec3& p) {
    ClosestPoint c = skin_bvh.closest(p);
    const Triangle& t = skin_bvh.triangles()[c.triangle];
    Vec3 n = c.barycentric[0] * skin_n[t.a] + c.barycentric[1] * skin_n[t.b] + c.barycentric[2] * skin_n[t.c];
    return (c.point - p).dot(n.normalized());
  };
  std::vector<std::pair<std::string, Vec3>> sites;
  std::vector<Vec3> site_n;  // outward skin normal at each site
  std::vector<double> target;
  for (const auto& [name, mm] : published) {
    int v = landmark_vertex(*landmarks, name);
    if (v < 0) return fail("registration: no skin landmark '" + name + "' for its published thickness");
    sites.push_back({name, skin.V[v]});
    site_n.push_back(skin_n[v]);
    target.push_back(mm);
  }
  const int m = static_cast<int>(sites.size());

  std::vector<int> probe;
  for (size_t v = 0; v < V0.size(); v += 8) probe.push_back(static_cast<int>(v));
  // Every pose below is a smooth motion of the placed bones, so one tree built here is refitted
  // to each instead of built again (the same answers: TriangleBvh::refit).
  const TriangleBvh placed(V0, T);
  auto tree_on = [&](const std::vector<Vec3>& W) {
    TriangleBvh bvh = placed;
    bvh.refit(W);
    return bvh;
  };
  auto residuals = [&](const Pose& p, std::vector<Vec3>* moved) {
    std::vector<Vec3> W(V0.size());
    for (size_t i = 0; i < V0.size(); ++i) W[i] = p.apply(V0[i], pivot, i >= static_cast<size_t>(nskull), condyles);
    const TriangleBvh bvh = tree_on(W);
    Eigen::VectorXd r(m + probe.size());
    for (int i = 0; i < m; ++i) r[i] = soft_tissue_depth(bvh, sites[i].second, site_n[i]) - target[i];
    for (size_t k = 0; k < probe.size(); ++k)
      r[m + k] = kClearanceWeight * std::max(0.0, kClearanceMm - depth_below_skin(W[probe[k]]));
    if (moved) *moved = std::move(W);
    return r;
  };

  // Levenberg-Marquardt with central differences: closest-point distance is only piecewise
  // smooth, and six parameters make numeric derivatives cheap.
  Pose pose;
  Eigen::VectorXd r = residuals(pose, nullptr);
  double lambda = 1e-2;
  for (int it = 0; it < 60; ++it) {
    Eigen::MatrixXd J(r.size(), Pose::kParams);
    const double h[Pose::kParams] = {1e-3, 0.05, 0.05, 1e-3, 1e-3, 1e-3, 1e-3, 0.05, 0.05};
    // r(pose + h e_k) at 2k, r(pose - h e_k) at 2k + 1: independent, so in parallel.
    std::vector<Eigen::VectorXd> side(2 * Pose::kParams);
    parallel_for(2 * Pose::kParams, threads, [&](int j) {
      Pose q = pose;
      q[j / 2] += j % 2 ? -h[j / 2] : h[j / 2];
      side[j] = residuals(q, nullptr);
    });
    for (int k = 0; k < Pose::kParams; ++k) J.col(k) = (side[2 * k] - side[2 * k + 1]) / (2 * h[k]);
    Eigen::MatrixXd A = J.transpose() * J;
    Eigen::VectorXd grad = J.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      Eigen::MatrixXd D = A;
      D.diagonal() += lambda * (A.diagonal().array() + 1e-9).matrix();
      Eigen::VectorXd dx = -D.ldlt().solve(grad);
      Pose trial = pose;
      for (int k = 0; k < Pose::kParams; ++k) trial[k] += dx[k];
      trial.clamp();
      Eigen::VectorXd rt = residuals(trial, nullptr);
      if (rt.squaredNorm() < r.squaredNorm()) {
        pose = trial;
        r = rt;
        lambda = std::max(lambda / 3, 1e-6);
        improved = true;
      } else {
        lambda *= 4;
      }
    }
    if (!improved || r.norm() < 1e-3) break;
  }

  std::vector<Vec3> W;
  r = residuals(pose, &W);
  BoneRegistration out;
  out.pitch_deg = pose[0] * 180 / M_PI;
  out.translation = shift + Vec3(0, pose[1], pose[2]);
  out.scale = pose.p.segment<3>(3).array().exp();
  out.jaw_pitch_deg = pose[6] * 180 / M_PI;
  out.jaw_translation = Vec3(0, pose[7], pose[8]);
  for (int i = 0; i < m; ++i) out.fits.push_back({sites[i].first, target[i], r[i] + target[i], 0});

  // Smooth correction: move the closest bone point of each landmark along the skin direction
  // by its remaining error, and spread that displacement with ridge-regularized Gaussian RBFs.
  // Several rounds, because each is partial and moving the bone changes which point is closest.
  for (int round = 0; round < 12; ++round) {
    const TriangleBvh bvh = tree_on(W);
    std::vector<Vec3> c(m), u(m);
    for (int i = 0; i < m; ++i) {
      Vec3 cp;
      double depth = soft_tissue_depth(bvh, sites[i].second, site_n[i], &cp);
      c[i] = cp;
      // Where the bone point should be: T behind the skin along the bone-to-skin direction
      // (the skin normal where bone shows through). Damped: partial steps converge.
      Vec3 e = depth > 1e-6 ? Vec3((sites[i].second - cp) / depth) : site_n[i];
      u[i] = 0.6 * (sites[i].second - target[i] * e - cp);
    }
    const double inv2s2 = 1.0 / (2 * rbf_sigma_mm * rbf_sigma_mm);
    Eigen::MatrixXd Phi(m, m);
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < m; ++j) Phi(i, j) = std::exp(-(c[i] - c[j]).squaredNorm() * inv2s2);
    Phi.diagonal().array() += 0.05;  // ridge: close landmarks must not fight
    Eigen::MatrixXd U(m, 3);
    for (int i = 0; i < m; ++i) U.row(i) = u[i].transpose();
    Eigen::MatrixXd Wts = Phi.ldlt().solve(U);
    for (Vec3& p : W) {
      Vec3 d = Vec3::Zero();
      for (int j = 0; j < m; ++j) d += std::exp(-(p - c[j]).squaredNorm() * inv2s2) * Wts.row(j).transpose();
      p += d;
    }
  }
  {
    const TriangleBvh b2 = tree_on(W);
    for (int i = 0; i < m; ++i) out.fits[i].smooth_mm = soft_tissue_depth(b2, sites[i].second, site_n[i]);
  }
  // Skull and jaw separately: pushing the lower teeth must not dent the maxilla above them.
  {
    std::vector<Vec3> skull(W.begin(), W.begin() + nskull), jaw(W.begin() + nskull, W.end());
    const ClosedSkin closed(skin.V, skin.F);
    out.pushed_vertices = push_behind_skin(&skull, closed, kPushMm) + push_behind_skin(&jaw, closed, kPushMm);
    std::copy(skull.begin(), skull.end(), W.begin());
    std::copy(jaw.begin(), jaw.end(), W.begin() + nskull);
  }
  const TriangleBvh bvh = tree_on(W);
  for (int i = 0; i < m; ++i) out.fits[i].final_mm = soft_tissue_depth(bvh, sites[i].second, site_n[i]);

  for (int v = 0; v < nskull; ++v) bones->skull.V[v] = W[v];
  for (size_t v = 0; v < bones->jaw.V.size(); ++v) bones->jaw.V[v] = W[nskull + v];
  return out;
}

}  // namespace facesculpt
