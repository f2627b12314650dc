#include "model/model_builder.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "bvh.h"
#include "corpus/bone_template.h"
#include "model/anatomy_sites.h"
#include "model/bone_frame.h"
#include "model/deformation_transfer.h"
#include "model/mirror.h"
#include "model/patch_layout.h"
#include "model/pca.h"
#include "model/subdivision.h"
#include "parallel_for.h"
#include "rigid_align.h"

namespace facesculpt {
namespace {

Eigen::VectorXd flatten(const std::vector<Vec3>& P) {
  Eigen::VectorXd x(3 * P.size());
  for (size_t i = 0; i < P.size(); ++i) x.segment<3>(3 * i) = P[i];
  return x;
}

// Sparse combination of the centred samples X (d x S, Gram G = X^T X) that reproduces y:
// min 1/2 |y - X w|^2 + lambda |w|_1 by coordinate descent on the Gram form.
Eigen::VectorXd lasso(const Eigen::MatrixXd& G, const Eigen::VectorXd& Xty, double lambda) {
  const Eigen::Index S = G.rows();
  Eigen::VectorXd w = Eigen::VectorXd::Zero(S), q = Eigen::VectorXd::Zero(S);  // q = G w
  for (int sweep = 0; sweep < 200; ++sweep) {
    double change = 0;
    for (Eigen::Index s = 0; s < S; ++s) {
      if (G(s, s) <= 1e-12) continue;
      double rho = Xty[s] - q[s] + G(s, s) * w[s];
      double nw = rho > lambda ? (rho - lambda) / G(s, s) : rho < -lambda ? (rho + lambda) / G(s, s) : 0.0;
      double delta = nw - w[s];
      if (delta != 0) {
        q += delta * G.col(s);
        w[s] = nw;
        change = std::max(change, std::abs(delta));
      }
    }
    if (change < 1e-10) break;
  }
  return w;
}

// For each vertex j of patch P, the index in Q's vertex list of the mirror of P's vertex j
// (mirror  #V, an involution); empty where Q does not hold all of them.
std::vector<size_t> mirror_locals(const Patch& P, const Patch& Q, const std::vector<int>& mirror) {
  std::vector<size_t> to(P.vertices.size());
  for (size_t j = 0; j < P.vertices.size(); ++j) {
    auto it = std::lower_bound(Q.vertices.begin(), Q.vertices.end(), mirror[P.vertices[j]]);
    if (it == Q.vertices.end() || *it != mirror[P.vertices[j]]) return {};
    to[j] = size_t(it - Q.vertices.begin());
  }
  return to;
}

// Makes Q the mirror image of P, whose vertices it holds mirrored: for Q's vertex to[j] at the
// mirror of P's vertex j, U_Q = M U_P,j and D_Q = M D_P,j (rows of each mode), the centroid
// mirrored, the variances kept. Leaves Q as it was where the vertex sets are not mirror images.
void mirror_patch(const Patch& P, const std::vector<int>& mirror, Patch* Q) {
  const size_t n = P.vertices.size();
  if (Q->vertices.size() != n) return;
  const std::vector<size_t> to = mirror_locals(P, *Q, mirror);
  if (to.empty()) return;
  Q->centroid = reflected(P.centroid);
  Q->mean.resize(n, 3);
  Q->modes.resize(3 * n, P.modes.cols());
  const Eigen::Vector3d M(-1, 1, 1);
  for (size_t j = 0; j < n; ++j) {
    Q->mean.row(to[j]) = P.mean.row(j).cwiseProduct(M.transpose());
    Q->modes.middleRows(3 * to[j], 3) = M.asDiagonal() * P.modes.middleRows(3 * j, 3);
  }
  Q->variance = P.variance;
  Q->variance_captured = P.variance_captured;
}

// The mirror image of mode y (3n) of patch P, whose vertices are their own mirror images as a
// set (a midline patch): (M y) at the mirror of vertex j is M y_j. Empty where the set is not.
Eigen::VectorXd mirrored_mode(const Patch& P, const std::vector<int>& mirror, const Eigen::VectorXd& y) {
  const std::vector<size_t> to = mirror_locals(P, P, mirror);
  if (to.empty()) return {};
  Eigen::VectorXd out(y.size());
  for (size_t j = 0; j < to.size(); ++j)
    out.segment<3>(3 * to[j]) = Eigen::Vector3d(-y[3 * j], y[3 * j + 1], y[3 * j + 2]);
  return out;
}

struct PatchData {
  Eigen::MatrixXd centred;  // 3n x S aligned shapes minus their mean
  Eigen::MatrixXd gram;     // S x S
};

BoneModel bone_model(const std::string& name, const std::vector<std::vector<Vec3>>& samples,
                     const std::vector<Triangle>& T, int max_modes) {
  const size_t S = samples.size(), n = samples[0].size();
  Eigen::MatrixXd X(3 * n, S);
  for (size_t s = 0; s < S; ++s) X.col(s) = flatten(samples[s]);
  Pca p = pca(X, max_modes);
  BoneModel b;
  b.name = name;
  b.triangles = T;
  b.mean.resize(n);
  for (size_t i = 0; i < n; ++i) b.mean[i] = p.mean.segment<3>(3 * i);
  // Keep the modes that explain 99% of the variance (at most max_modes).
  int keep = 0;
  double acc = 0;
  while (keep < p.variance.size() && acc < 0.99 * p.total_variance) acc += p.variance[keep++];
  b.modes = p.modes.leftCols(keep);
  b.variance = p.variance.head(keep);
  Vec3 c = Vec3::Zero();
  for (const Vec3& v : b.mean) c += v / static_cast<double>(n);
  b.pivot = c;
  return b;
}

// The corpus' helpers (at the mean of all its subjects) moved onto the model's mean face (of
// the training subjects, subdivided) by their anchors' similarity fit; the anchors, corpus
// vertices, keep their indices through subdivision (docs/design.md#helpers).
std::vector<HelperMesh> helpers_at_mean(const CorpusData& corpus, const std::vector<Vec3>& mean_face) {
  const int nv0 = static_cast<int>(corpus.subjects[0].face.size());
  std::vector<Vec3> corpus_mean(nv0, Vec3::Zero());
  for (const CorpusSubject& s : corpus.subjects)
    for (int v = 0; v < nv0; ++v) corpus_mean[v] += s.face[v] / static_cast<double>(corpus.subjects.size());
  std::vector<HelperMesh> out = corpus.helpers;
  for (HelperMesh& h : out) {
    h.anchors = nearest_skin_vertices(corpus_mean, nv0, h.V, kHelperAnchorCount);
    h.V = transformed(similarity_fit(gather(corpus_mean, h.anchors), gather(mean_face, h.anchors)), h.V);
  }
  return out;
}

// The labels of the mean face: the training subjects' mean age and BMI, and the fractions of
// them male and of each ethnicity, in the units of the semantic sliders (whose 0 is this face).
CharacterLabels training_labels(const CorpusData& corpus, int S) {
  CharacterLabels l;
  l.age = l.gender = l.bmi = 0;
  l.ethnic = {0, 0, 0};
  for (int s = 0; s < S; ++s) {
    const CorpusSubject& c = corpus.subjects[s];
    l.age += c.age / S;
    l.bmi += c.bmi / S;
    l.gender += (c.male ? 1.0 : 0.0) / S;
    l.ethnic[c.ethnicity] += 1.0 / S;
  }
  return l;
}

}  // namespace

Result<Model> build_model(const CorpusData& corpus, const BuildOptions& opt) {
  const int S_all = static_cast<int>(corpus.subjects.size());
  if (opt.holdout < 0 || opt.holdout > S_all - 2)
    return fail("--holdout must be between 0 and " + std::to_string(S_all - 2) + " (corpus has " +
                std::to_string(S_all) + " subjects)");
  const int S = S_all - opt.holdout;
  if (opt.modes < 1 || opt.modes > S - 1)
    return fail("--modes must be between 1 and " + std::to_string(S - 1) + " for " + std::to_string(S) +
                " training subjects");
  if (opt.subdivide < 0 || opt.subdivide > 3) return fail("--subdivide must be between 0 and 3");
  const int nv0 = static_cast<int>(corpus.subjects[0].face.size());
  if (opt.patches < 1 || opt.patches > nv0 / 8)
    return fail("--patches must be between 1 and " + std::to_string(nv0 / 8) + " for a face of " + std::to_string(nv0) +
                " vertices");
  auto stage = [&](const std::string& s) {
    if (opt.progress) opt.progress(s);
  };

  Model m;
  m.modes = opt.modes;
  m.subdivisions = opt.subdivide;
  m.seed = opt.seed;
  for (int s = 0; s < S_all; ++s) (s < S ? m.training_ids : m.holdout_ids).push_back(corpus.subjects[s].id);

  stage("subdividing the face " + std::to_string(opt.subdivide) + "x");
  Subdivision sub = catmull_clark(nv0, corpus.face_F, opt.subdivide);
  std::vector<std::vector<Vec3>> faces(S);
  parallel_for(S, opt.threads, [&](int s) { faces[s] = subdivide_positions(sub, corpus.subjects[s].face); });
  const int nv = static_cast<int>(faces[0].size());
  m.faces = sub.F;
  // The exact map where the corpus carries MakeHuman's base mesh (its character); else the
  // training faces' mean's nearest mirror images.
  m.mirror = exact_mirror_map(corpus.character, sub, size_t(nv0));
  if (m.mirror.empty()) {
    std::vector<Vec3> mean(nv, Vec3::Zero());
    for (int s = 0; s < S; ++s)
      for (int v = 0; v < nv; ++v) mean[v] += faces[s][v] / S;
    m.mirror = nearest_mirror_map(mean);
  }
  // The training set (docs/design.md#symmetry): the subjects, and for a symmetric model each
  // one's mirror image after them (skin, bones and labels), so that every mean, mode, direction
  // and anatomical sample the corpus gives is symmetric. N of them; subject[t] has the labels.
  const int N = opt.symmetric ? 2 * S : S;
  std::vector<const CorpusSubject*> subject(N);
  std::vector<std::vector<Vec3>> skulls(N), jaws(N);
  for (int s = 0; s < S; ++s) {
    subject[s] = &corpus.subjects[s];
    skulls[s] = corpus.subjects[s].skull;
    jaws[s] = corpus.subjects[s].jaw;
  }
  if (opt.symmetric) {
    stage("mirroring the training subjects");
    faces.resize(N);
    // The bones' template is not symmetric (its triangulation differs side to side): each bone
    // vertex's mirror is the nearest point of the corpus' mean bone to its mirror image.
    auto corpus_mean = [&](auto bone) {
      std::vector<Vec3> mean((corpus.subjects[0].*bone).size(), Vec3::Zero());
      for (const CorpusSubject& c : corpus.subjects)
        for (size_t v = 0; v < mean.size(); ++v) mean[v] += (c.*bone)[v] / double(S_all);
      return mean;
    };
    const std::vector<Triangle> skull_T = triangulate(corpus.skull_F), jaw_T = triangulate(corpus.jaw_F);
    const auto skull_map = surface_mirror_map(corpus_mean(&CorpusSubject::skull), skull_T);
    const auto jaw_map = surface_mirror_map(corpus_mean(&CorpusSubject::jaw), jaw_T);
    parallel_for(S, opt.threads, [&](int s) {
      subject[S + s] = &corpus.subjects[s];
      faces[S + s] = mirrored(faces[s], m.mirror);
      skulls[S + s] = mirrored(skulls[s], skull_map, skull_T);
      jaws[S + s] = mirrored(jaws[s], jaw_map, jaw_T);
    });
  }
  m.mean_face.assign(nv, Vec3::Zero());
  for (int t = 0; t < N; ++t)
    for (int v = 0; v < nv; ++v) m.mean_face[v] += faces[t][v] / N;
  m.normals = vertex_normals(m.mean_face, m.faces);
  m.landmarks = corpus.landmarks;
  if (!corpus.face_uv.empty()) m.uv = subdivide_uvs(sub, corpus.face_uv);
  m.helpers = helpers_at_mean(corpus, m.mean_face);
  if (!corpus.character.empty()) {
    m.character = corpus.character;
    m.character.mean = training_labels(corpus, S);
  }
  if (!corpus.expressions.empty()) {
    // From the corpus' mean head onto the training subjects' (they differ by the held-out
    // subjects, and by their mirror images), then refined like the positions (Catmull-Clark is
    // linear in them).
    stage("carrying the expressions onto the mean face");
    std::vector<Vec3> all(nv0, Vec3::Zero()), train(nv0, Vec3::Zero());
    for (int s = 0; s < S_all; ++s)
      for (int v = 0; v < nv0; ++v) {
        all[v] += corpus.subjects[s].face[v] / S_all;
        if (s < S) train[v] += corpus.subjects[s].face[v] / S;
      }
    // Subdivision keeps the corpus vertices first, and the mirror maps them among themselves.
    const bool coarse_pairs = std::all_of(m.mirror.begin(), m.mirror.begin() + nv0, [&](int u) { return u < nv0; });
    if (opt.symmetric && coarse_pairs) {
      const std::vector<Vec3> image = mirrored(train, std::vector<int>(m.mirror.begin(), m.mirror.begin() + nv0));
      for (int v = 0; v < nv0; ++v) train[v] = 0.5 * (train[v] + image[v]);
    }
    auto carried = carry_expressions(all, train, corpus.face_F, corpus.expressions);
    if (!carried) return carried;
    for (Expression& e : *carried) m.expressions.push_back({e.name, subdivide_positions(sub, e.delta)});
    // A rig's left and right shapes are mirror images (the scans' were 1-3 mm apart); a
    // symmetric model's other shapes are their own.
    symmetrize_pairs(&m.expressions, m.mirror, opt.symmetric);
  }

  stage("laying out " + std::to_string(opt.patches) + " patches");
  LayoutOptions layout;
  layout.patches = opt.patches;
  layout.band = opt.band;
  layout.seed = opt.seed;
  if (opt.symmetric) layout.mirror = m.mirror;
  for (const char* corner : {"mouth_corner_l", "mouth_corner_r"}) {
    auto it = m.landmarks.find(corner);
    if (it == m.landmarks.end() || opt.mouth_corner_radius <= 0) continue;
    layout.regions.push_back({m.mean_face[it->second], opt.mouth_corner_radius, opt.mouth_corner_band});
  }
  // A symmetric layout needs mirrored regions: the right corner's is the left's mirror image.
  if (opt.symmetric && layout.regions.size() == 2) layout.regions[1].centre = reflected(layout.regions[0].centre);
  PatchLayout L = layout_patches(m.mean_face, m.faces, layout);
  const bool symmetric = !L.partner.empty();
  m.patch_mirror = L.partner;
  const int K = opt.patches;
  m.patches.resize(K);
  std::vector<PatchData> pdata(K);

  stage("patch PCA (" + std::to_string(opt.modes) + " modes)");
  parallel_for(K, opt.threads, [&](int k) {
    Patch& P = m.patches[k];
    P.vertices = L.vertices[k];
    P.weight = L.weight[k];
    P.neighbours = L.neighbours[k];
    const size_t n = P.vertices.size();
    // Generalized Procrustes: align every subject's patch to the running mean, twice.
    std::vector<std::vector<Vec3>> shape(N, std::vector<Vec3>(n));
    for (int s = 0; s < N; ++s)
      for (size_t i = 0; i < n; ++i) shape[s][i] = faces[s][P.vertices[i]];
    std::vector<Vec3> ref(n);
    for (size_t i = 0; i < n; ++i) ref[i] = m.mean_face[P.vertices[i]];
    for (int round = 0; round < 2; ++round) {
      std::vector<Vec3> next(n, Vec3::Zero());
      for (int s = 0; s < N; ++s) {
        Eigen::Matrix3d R;
        Vec3 t;
        rigid_align(shape[s], ref, &R, &t);
        for (size_t i = 0; i < n; ++i) {
          shape[s][i] = R * shape[s][i] + t;
          next[i] += shape[s][i] / N;
        }
      }
      ref = next;
    }
    // The patch's rest shape is the mean face itself, so that the rest parameters reproduce
    // the mean face exactly and neighbouring patches agree there (E_O = 0 at rest): the aligned
    // shapes are brought onto the mean-face patch, and the modes describe the spread about it.
    std::vector<Vec3> mean_patch(n);
    for (size_t i = 0; i < n; ++i) mean_patch[i] = m.mean_face[P.vertices[i]];
    {
      Eigen::Matrix3d R;
      Vec3 t;
      rigid_align(ref, mean_patch, &R, &t);
      for (auto& sh : shape)
        for (Vec3& x : sh) x = R * x + t;
    }
    Eigen::MatrixXd X(3 * n, N);
    for (int s = 0; s < N; ++s) X.col(s) = flatten(shape[s]);
    const Eigen::VectorXd center = flatten(mean_patch);
    Pca p = pca(X, opt.modes, &center);
    P.centroid = Vec3::Zero();
    for (const Vec3& r : mean_patch) P.centroid += r / static_cast<double>(n);
    P.mean.resize(n, 3);
    for (size_t i = 0; i < n; ++i) P.mean.row(i) = (mean_patch[i] - P.centroid).transpose();
    P.modes = Eigen::MatrixXd::Zero(3 * n, opt.modes);
    P.variance = Eigen::VectorXd::Zero(opt.modes);
    P.modes.leftCols(p.modes.cols()) = p.modes;
    P.variance.head(p.variance.size()) = p.variance;
    P.variance_captured = p.total_variance > 0 ? p.variance.sum() / p.total_variance : 1.0;
    pdata[k].centred = X.colwise() - p.mean;
    pdata[k].gram = pdata[k].centred.transpose() * pdata[k].centred;
  });

  if (symmetric) {
    // A partner's subspace is its patch's mirror image, exactly: PCA of the mirrored data gives
    // it only up to each mode's sign and the order of nearly equal variances.
    for (int k = 0; k < K; ++k)
      if (L.partner[k] > k) mirror_patch(m.patches[k], m.mirror, &m.patches[L.partner[k]]);
  }

  stage("bone PCA");
  {
    m.skull = bone_model("skull", skulls, triangulate(corpus.skull_F), opt.max_bone_modes);
    m.jaw = bone_model("jaw", jaws, triangulate(corpus.jaw_F), opt.max_bone_modes);
    // The jaw turns about its condyles: the mean of its top 2% of vertices.
    std::vector<double> ys;
    for (const Vec3& v : m.jaw.mean) ys.push_back(v.y());
    std::sort(ys.begin(), ys.end());
    const double cut = ys[ys.size() * 98 / 100];
    Vec3 c = Vec3::Zero();
    int cn = 0;
    for (const Vec3& v : m.jaw.mean)
      if (v.y() >= cut) {
        c += v;
        ++cn;
      }
    m.jaw.pivot = c / cn;
  }

  stage("anatomical samples and their sparse subspace");
  {
    std::vector<Vec3> BV;
    std::vector<Triangle> BT;
    bone_soup({m.skull.mean, corpus.skull_F}, {m.jaw.mean, corpus.jaw_F}, &BV, &BT);
    const int skull_tris = static_cast<int>(m.skull.triangles.size());
    TriangleBvh bvh(BV, BT);
    std::vector<std::vector<std::pair<int, int>>> owners(nv);  // vertex -> (patch, local)
    for (int k = 0; k < K; ++k)
      for (size_t i = 0; i < m.patches[k].vertices.size(); ++i)
        owners[m.patches[k].vertices[i]].push_back({k, static_cast<int>(i)});
    struct Site {
      int v, tri;
      Vec3 bary, normal, direction, frame;  // normal: outward triangle normal; direction: bone to skin
      double thickness;                     // the mean face's, so that the rest state has E_A = 0
    };
    // The skin E_A samples: over bone within max_sample_thickness_mm, in front of it.
    // Cartilage (nose tip, ears) and deep tissue are left free; under 0.5 mm the skin touches
    // bone and has no thickness to keep.
    std::vector<ClosestPoint> closest(nv);
    std::vector<char> covered(nv, 0);
    parallel_for(nv, opt.threads, [&](int v) {
      const ClosestPoint c = bvh.closest(m.mean_face[v]);
      closest[v] = c;
      covered[v] = c.distance >= 0.5 && c.distance <= opt.max_sample_thickness_mm &&
                   (m.mean_face[v] - c.point).dot(m.normals[v]) > 0;
    });
    const std::vector<int>& mirror = m.mirror;
    if (symmetric) {
      const std::vector<char> one_side = covered;
      for (int v = 0; v < nv; ++v) covered[v] = one_side[v] && one_side[mirror[v]];
    }
    std::vector<Site> sites;
    // One site per sample_stride corpus vertices of that skin (of the first nv0 after
    // subdivision, so the count does not grow with --subdivide), spread evenly over it; a
    // symmetric model's spread over the left side and the midline, and mirrored.
    std::vector<int> candidates, half;
    for (int v = 0; v < nv0; ++v)
      if (covered[v]) {
        candidates.push_back(v);
        if (mirror[v] == v || m.mean_face[v].x() > 0) half.push_back(v);
      }
    const size_t stride = static_cast<size_t>(std::max(1, opt.sample_stride));
    const size_t count = (candidates.size() + stride - 1) / stride;
    std::vector<int> chosen;
    if (symmetric) {
      // h on the half give 2 h - (those on the midline) in all: h again with the midline's count.
      size_t h = (count + 1) / 2;
      for (int round = 0; round < 2; ++round) {
        chosen = farthest_point_sites(m.mean_face, half, h);
        const size_t on_midline = std::count_if(chosen.begin(), chosen.end(), [&](int v) { return mirror[v] == v; });
        h = (count + on_midline + 1) / 2;
      }
      const size_t left = chosen.size();
      for (size_t i = 0; i < left; ++i)
        if (mirror[chosen[i]] != chosen[i]) chosen.push_back(mirror[chosen[i]]);
      std::sort(chosen.begin(), chosen.end());
    } else {
      chosen = farthest_point_sites(m.mean_face, candidates, count);
    }
    for (int v : chosen) {
      const ClosestPoint& c = closest[v];
      const Triangle& t = BT[c.triangle];
      const Vec3 u = (m.mean_face[v] - c.point).normalized();
      Vec3 e1, e2, n;
      triangle_frame(BV[t.a], BV[t.b], BV[t.c], u, &e1, &e2, &n);
      sites.push_back({v, c.triangle, c.barycentric, n, u, Vec3(u.dot(e1), u.dot(e2), u.dot(n)), c.distance});
    }
    // Per subject: bone point (same triangle and weights on the subject's bone), direction and
    // thickness, each centred on its corpus mean (the subspace combines the deviations).
    const size_t ns = sites.size();
    std::vector<int> site_of_vertex(nv, -1);  // -1 where no site; sites[i].v == chosen[i]
    for (size_t i = 0; i < ns; ++i) site_of_vertex[sites[i].v] = static_cast<int>(i);
    std::vector<Eigen::MatrixXd> bpt(ns, Eigen::MatrixXd(3, N)), bnr(ns, Eigen::MatrixXd(3, N));
    std::vector<Eigen::VectorXd> thk(ns, Eigen::VectorXd(N));
    for (int s = 0; s < N; ++s) {
      std::vector<Vec3> SBV = skulls[s];
      SBV.insert(SBV.end(), jaws[s].begin(), jaws[s].end());
      for (size_t i = 0; i < ns; ++i) {
        const Triangle& t = BT[sites[i].tri];
        Vec3 b = sites[i].bary[0] * SBV[t.a] + sites[i].bary[1] * SBV[t.b] + sites[i].bary[2] * SBV[t.c];
        Vec3 n = frame_direction(SBV[t.a], SBV[t.b], SBV[t.c], sites[i].normal, sites[i].frame);
        bpt[i].col(s) = b;
        bnr[i].col(s) = n;
        thk[i][s] = (faces[s][sites[i].v] - b).dot(n);
      }
    }
    for (size_t i = 0; i < ns; ++i) {
      thk[i].array() -= thk[i].mean();
      bpt[i].colwise() -= Eigen::Vector3d(bpt[i].rowwise().mean());
      bnr[i].colwise() -= Eigen::Vector3d(bnr[i].rowwise().mean());
    }
    if (symmetric) {
      // Site i on subject t and its mirror site i' on t's mirror image (t + S) mod N see the
      // same anatomy mirrored, but the bones' template is not symmetric and a mirrored
      // subject's bones come through the nearest surface point, so the two deviations differ a
      // little; each pair takes their mean, (d_i,t + M d_i',(t+S)) / 2 (a midline site is its
      // own i'). Otherwise the anatomy's subspace tilts a symmetric drag: on the suite's model
      // its clicks came out 0.110 mm apart mirrored, none with these deviations zeroed.
      // D  r by N deviations of sites i and j (one row: thickness; three: a point or a direction,
      // mirrored by M).
      auto pair_mean = [&](Eigen::MatrixXd* Di, Eigen::MatrixXd* Dj, const Eigen::VectorXd& M) {
        Eigen::MatrixXd a(Di->rows(), N), b(Di->rows(), N);
        for (int t = 0; t < N; ++t) {
          const int u = (t + S) % N;
          a.col(t) = 0.5 * (Di->col(t) + M.cwiseProduct(Dj->col(u)));
          b.col(u) = M.cwiseProduct(a.col(t));
        }
        *Di = std::move(a), *Dj = std::move(b);
      };
      const Eigen::VectorXd one = Eigen::VectorXd::Ones(1), M = Eigen::Vector3d(-1, 1, 1);
      for (size_t i = 0; i < ns; ++i) {
        const int j = site_of_vertex[mirror[sites[i].v]];
        if (j < int(i)) continue;  // each pair once, from its lower site; none where unpaired
        Eigen::MatrixXd ti = thk[i].transpose(), tj = thk[j].transpose();
        pair_mean(&ti, &tj, one);
        thk[i] = ti.transpose(), thk[j] = tj.transpose();
        pair_mean(&bpt[i], &bpt[j], M);
        pair_mean(&bnr[i], &bnr[j], M);
      }
    }
    // Each site's weight is the skin it stands for (its geodesic cell on the covered skin),
    // shared by the patches that see it: the term's stiffness per unit area, whatever the
    // stride, the subdivision or the overlap (docs/design.md#anatomy-weight).
    std::vector<double> area =
        site_areas(m.mean_face, triangulate(m.faces), covered, chosen);  // sites[i].v == chosen[i]
    if (symmetric) {
      // A site and its mirror stand for the same skin (the cells' Dijkstra breaks its ties one way).
      const std::vector<double> one_side = area;
      for (size_t i = 0; i < ns; ++i)
        if (site_of_vertex[mirror[chosen[i]]] >= 0)
          area[i] = 0.5 * (one_side[i] + one_side[site_of_vertex[mirror[chosen[i]]]]);
    }
    for (size_t i = 0; i < ns; ++i) {
      const Site& site = sites[i];
      for (auto [k, local] : owners[site.v]) {
        AnatomicalSample a;
        a.vertex = site.v;
        a.patch = k;
        a.local = local;
        a.triangle = site.tri < skull_tris ? site.tri : site.tri - skull_tris;
        a.bone = site.tri < skull_tris ? 0 : 1;
        a.barycentric = site.bary;
        a.normal = site.direction;
        a.frame = site.frame;
        a.thickness = site.thickness;
        a.weight = area[i] / (owners[site.v].size() * kAnatomyUnitArea);
        a.d_thickness = Eigen::VectorXd::Zero(opt.modes);
        a.d_point = Eigen::MatrixXd::Zero(3, opt.modes);
        a.d_normal = Eigen::MatrixXd::Zero(3, opt.modes);
        m.samples.push_back(std::move(a));
      }
    }
    // Each patch mode as a sparse combination of subjects; samples take the same weights.
    std::vector<std::vector<int>> samples_of(K);
    for (size_t j = 0; j < m.samples.size(); ++j) samples_of[m.samples[j].patch].push_back(static_cast<int>(j));
    // W[k]  N by M: each of patch k's modes as weights over the training subjects. In a
    // symmetric model subject t's mirror image is subject (t + S) mod N, and a partner's weights
    // are its patch's so swapped: the lasso's coordinate descent, whose order is the subjects',
    // does not find that itself where a subject and its mirror image are nearly alike.
    auto swapped = [&](const Eigen::VectorXd& w) {
      Eigen::VectorXd out(N);
      for (int t = 0; t < N; ++t) out[(t + S) % N] = w[t];
      return out;
    };
    std::vector<Eigen::MatrixXd> W(K);
    parallel_for(K, opt.threads, [&](int k) {
      if (symmetric && L.partner[k] < k) return;
      const Patch& P = m.patches[k];
      W[k] = Eigen::MatrixXd::Zero(N, opt.modes);
      for (int mode = 0; mode < opt.modes; ++mode) {
        Eigen::VectorXd y = P.modes.col(mode);
        if (y.squaredNorm() == 0) continue;
        Eigen::VectorXd Xty = pdata[k].centred.transpose() * y;
        Eigen::VectorXd w = lasso(pdata[k].gram, Xty, 0.02 * Xty.cwiseAbs().maxCoeff());
        if (symmetric && L.partner[k] == k) {
          // A midline patch's mode is its own mirror image, or its negative (p = +-1): so are
          // its weights.
          const Eigen::VectorXd My = mirrored_mode(P, m.mirror, y);
          const double p = My.size() ? y.dot(My) / y.squaredNorm() : 0;
          if (std::abs(p) > 0.99) w = 0.5 * (w + (p > 0 ? 1 : -1) * swapped(w));
        }
        W[k].col(mode) = w;
      }
    });
    if (symmetric)
      for (int k = 0; k < K; ++k)
        if (L.partner[k] < k) {
          W[k].resize(N, opt.modes);
          for (int mode = 0; mode < opt.modes; ++mode) W[k].col(mode) = swapped(W[L.partner[k]].col(mode));
        }
    for (int k = 0; k < K; ++k)
      for (int j : samples_of[k]) {
        AnatomicalSample& a = m.samples[j];
        const int i = site_of_vertex[a.vertex];
        a.d_thickness = W[k].transpose() * thk[i];
        if (opt.bone_point_subspace) a.d_point = bpt[i] * W[k];
        a.d_normal = bnr[i] * W[k];
      }
  }

  stage("semantic differentials");
  {
    auto direction = [&](const std::string& name, const std::string& unit, double lo, double hi,
                         const std::function<double(const CorpusSubject&)>& x, bool regression) {
      SemanticDirection d;
      d.name = name;
      d.unit = unit;
      d.lo = lo;
      d.hi = hi;
      auto field = [&](const std::function<const std::vector<Vec3>&(int)>& get) {
        const size_t n = get(0).size();
        std::vector<Vec3> out(n, Vec3::Zero());
        double xm = 0;
        for (int s = 0; s < N; ++s) xm += x(*subject[s]) / N;
        if (regression) {
          // Least-squares slope per unit: sum (x - xm)(p - pm) / sum (x - xm)^2.
          std::vector<Vec3> pm(n, Vec3::Zero());
          for (int s = 0; s < N; ++s)
            for (size_t v = 0; v < n; ++v) pm[v] += get(s)[v] / N;
          double sxx = 0;
          for (int s = 0; s < N; ++s) {
            double dx = x(*subject[s]) - xm;
            sxx += dx * dx;
            for (size_t v = 0; v < n; ++v) out[v] += dx * (get(s)[v] - pm[v]);
          }
          for (Vec3& o : out) o /= std::max(sxx, 1e-12);
        } else {
          // Group mean (x = 1) minus the reference: the other group for gender (x in {0, 1}
          // both present), the global mean for an ethnicity.
          std::vector<Vec3> in(n, Vec3::Zero()), ref(n, Vec3::Zero());
          int nin = 0, nref = 0;
          for (int s = 0; s < N; ++s) {
            bool member = x(*subject[s]) > 0.5;
            if (member) ++nin;
            if (name == "gender" ? !member : true) ++nref;
            for (size_t v = 0; v < n; ++v) {
              if (member) in[v] += get(s)[v];
              if (name == "gender" ? !member : true) ref[v] += get(s)[v];
            }
          }
          for (size_t v = 0; v < n; ++v) out[v] = in[v] / std::max(nin, 1) - ref[v] / std::max(nref, 1);
        }
        return out;
      };
      d.face = field([&](int s) -> const std::vector<Vec3>& { return faces[s]; });
      d.skull = field([&](int s) -> const std::vector<Vec3>& { return skulls[s]; });
      d.jaw = field([&](int s) -> const std::vector<Vec3>& { return jaws[s]; });
      m.semantics.push_back(std::move(d));
    };
    double amin = 1e300, amax = -1e300, bmin = 1e300, bmax = -1e300;
    for (int s = 0; s < S; ++s) {
      amin = std::min(amin, corpus.subjects[s].age);
      amax = std::max(amax, corpus.subjects[s].age);
      bmin = std::min(bmin, corpus.subjects[s].bmi);
      bmax = std::max(bmax, corpus.subjects[s].bmi);
    }
    direction(
        "age", "year", amin, amax, [](const CorpusSubject& c) { return c.age; }, true);
    direction(
        "bmi", "kg/m^2", bmin, bmax, [](const CorpusSubject& c) { return c.bmi; }, true);
    direction(
        "gender", "fraction", 0, 1, [](const CorpusSubject& c) { return c.male ? 1.0 : 0.0; }, false);
    const char* eth[3] = {"african", "asian", "caucasian"};
    for (int e = 0; e < 3; ++e)
      direction(
          eth[e], "fraction", 0, 1, [e](const CorpusSubject& c) { return c.ethnicity == e ? 1.0 : 0.0; }, false);
  }
  return m;
}

Eigen::VectorXd patch_fit(const Patch& P, const std::vector<Vec3>& face, Eigen::Matrix3d* R, Vec3* t) {
  const size_t n = P.vertices.size();
  std::vector<Vec3> target(n), shape(n);
  for (size_t i = 0; i < n; ++i) target[i] = face[P.vertices[i]];
  Eigen::VectorXd alpha = Eigen::VectorXd::Zero(P.modes.cols());
  // Alternate: rigid fit of the current patch shape, then coefficients of the aligned target.
  for (int it = 0; it < 4; ++it) {
    for (size_t i = 0; i < n; ++i)
      shape[i] = P.centroid + P.mean.row(i).transpose() + P.modes.middleRows(3 * i, 3) * alpha;
    rigid_align(shape, target, R, t);
    Eigen::VectorXd local(3 * n);
    for (size_t i = 0; i < n; ++i)
      local.segment<3>(3 * i) = R->transpose() * (target[i] - *t) - P.centroid - P.mean.row(i).transpose();
    alpha = P.modes.transpose() * local;
  }
  return alpha;
}

std::vector<Vec3> reconstruct_from_patches(const Model& model, const std::vector<Vec3>& face) {
  std::vector<Vec3> out(face.size(), Vec3::Zero());
  for (const Patch& P : model.patches) {
    Eigen::Matrix3d R;
    Vec3 t;
    const Eigen::VectorXd alpha = patch_fit(P, face, &R, &t);
    for (size_t i = 0; i < P.vertices.size(); ++i) {
      Vec3 x = R * (P.centroid + P.mean.row(i).transpose() + P.modes.middleRows(3 * i, 3) * alpha) + t;
      out[P.vertices[i]] += P.weight[i] * x;
    }
  }
  return out;
}

}  // namespace facesculpt
