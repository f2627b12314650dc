// The anatomical local model, built from the ctest fixture's stand-in corpus (24 subjects).
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>

#include "bvh.h"
#include "corpus/closed_skin.h"
#include "corpus/corpus_builder.h"
#include "corpus/makehuman_head.h"
#include "corpus/subject_draw.h"
#include "eval/evaluation.h"
#include "model/bone_frame.h"
#include "model/corpus_reader.h"
#include "model/model_builder.h"
#include "model/model_io.h"
#include "model/pca.h"
#include "model_fixture.h"
#include "solver/gauss_newton.h"
#include "solver/solver.h"
#include "test_data.h"

namespace facesculpt {
namespace {

// Removes from a displacement field d (on points P) its best infinitesimal rigid motion
// t + w x (p - c): the corpus aligns every head, so placement is not part of any direction.
std::vector<Vec3> without_rigid(const std::vector<Vec3>& d, const std::vector<Vec3>& P) {
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : P) c += p / static_cast<double>(P.size());
  Eigen::MatrixXd A(3 * P.size(), 6);
  Eigen::VectorXd b(3 * P.size());
  for (size_t i = 0; i < P.size(); ++i) {
    Vec3 r = P[i] - c;
    Eigen::Matrix3d cross;
    cross << 0, r.z(), -r.y(), -r.z(), 0, r.x(), r.y(), -r.x(), 0;  // w x r = cross * w
    A.block<3, 3>(3 * i, 0) = Eigen::Matrix3d::Identity();
    A.block<3, 3>(3 * i, 3) = cross;
    b.segment<3>(3 * i) = d[i];
  }
  Eigen::VectorXd x = A.colPivHouseholderQr().solve(b);
  Eigen::VectorXd rest = b - A * x;
  std::vector<Vec3> out(P.size());
  for (size_t i = 0; i < P.size(); ++i) out[i] = rest.segment<3>(3 * i);
  return out;
}

double cosine(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double ab = 0, aa = 0, bb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    ab += a[i].dot(b[i]);
    aa += a[i].squaredNorm();
    bb += b[i].squaredNorm();
  }
  return ab / std::sqrt(aa * bb);
}

// The mirror map is the base mesh's exact symmetry (MakeHuman's hm08 is mirror-symmetric to
// the last digit and the face is cropped symmetrically): an involution whose pairs are mirror
// images in the base positions to 0.01 mm, the midline (x = 0 there) its own mirror, at every
// subdivision; the mean face's nearest mirror images would pair some vertices otherwise.
TEST_F(ModelTest, TheMirrorMapIsTheBaseMeshsExactSymmetry) {
  const CharacterRig& rig = model_->character;
  ASSERT_FALSE(rig.empty());
  const std::vector<int>& M = model_->mirror;
  const size_t nv0 = rig.face_body.size();
  ASSERT_EQ(M.size(), model_->mean_face.size());
  int midline = 0, unlike_nearest = 0;
  for (size_t v = 0; v < M.size(); ++v) {
    ASSERT_GE(M[v], 0);
    EXPECT_EQ(M[M[v]], int(v)) << v;
    if (v >= nv0) continue;
    const Vec3 b = rig.body[rig.face_body[v]], bm = rig.body[rig.face_body[M[v]]];
    EXPECT_LT((Vec3(-b.x(), b.y(), b.z()) - bm).norm(), 0.01) << v;
    EXPECT_EQ(M[v] == int(v), std::abs(b.x()) < 0.01) << v;
    midline += M[v] == int(v);
  }
  // Against the mean face's nearest mirror images (the map of a model without the base mesh).
  for (size_t v = 0; v < M.size(); ++v) {
    const Vec3 q(-model_->mean_face[v].x(), model_->mean_face[v].y(), model_->mean_face[v].z());
    int best = 0;
    for (size_t u = 0; u < M.size(); ++u)
      if ((model_->mean_face[u] - q).squaredNorm() < (model_->mean_face[best] - q).squaredNorm()) best = int(u);
    unlike_nearest += best != M[v];
  }
  std::printf(
      "mirror map: %zu vertices, %d on the midline; %d paired otherwise than the mean face's nearest mirror image\n",
      M.size(), midline, unlike_nearest);
  EXPECT_GT(midline, 10);
  BuildOptions o;
  o.patches = 40;
  o.subdivide = 1;
  auto fine = build_model(*corpus_, o);
  ASSERT_TRUE(fine.ok()) << fine.error();
  for (size_t v = 0; v < fine->mirror.size(); ++v) ASSERT_EQ(fine->mirror[fine->mirror[v]], int(v)) << v;
  EXPECT_GT(fine->mirror.size(), 3 * M.size());
}

// docs/design.md#symmetry: a symmetric model (the default) is its own mirror image. Trained on
// each subject and its mirror image, its mean face, its semantic directions' face fields and
// its expressions are symmetric to rounding; each patch has a partner holding the mirrored
// vertices with the same weights and the mirrored mean and modes exactly; the anatomical
// samples come in mirror pairs with the same weights. The bones' template is not symmetric (its
// triangulation differs side to side), so the bones are symmetric only as surfaces, through the
// nearest point of the surface to each vertex's mirror image: half as far from their mirror
// image as an asymmetric build's or less; and a pair's thickness as much as the bone under it.
TEST_F(ModelTest, ASymmetricModelIsItsOwnMirrorImage) {
  const Model& m = *model_;
  const std::vector<int>& mirror = m.mirror;
  auto M = [](const Vec3& x) { return Vec3(-x.x(), x.y(), x.z()); };
  auto asymmetry = [&](const std::vector<Vec3>& F) {
    double most = 0;
    for (size_t v = 0; v < F.size(); ++v) most = std::max(most, (F[v] - M(F[mirror[v]])).norm());
    return most;
  };
  EXPECT_LT(asymmetry(m.mean_face), 1e-9);
  for (const SemanticDirection& d : m.semantics) EXPECT_LT(asymmetry(d.face), 1e-9) << d.name;
  for (const Expression& e : m.expressions)
    if (mirror_name(e.name).empty()) EXPECT_LT(asymmetry(e.delta), 1e-9) << e.name;

  const int K = int(m.patches.size());
  ASSERT_EQ(int(m.patch_mirror.size()), K);
  int pairs = 0, midline = 0;
  for (int k = 0; k < K; ++k) {
    const Patch &P = m.patches[k], &Q = m.patches[m.patch_mirror[k]];
    ASSERT_EQ(m.patch_mirror[m.patch_mirror[k]], k);
    (m.patch_mirror[k] == k ? midline : pairs) += 1;
    ASSERT_EQ(P.vertices.size(), Q.vertices.size()) << k;
    EXPECT_NEAR((Q.centroid - M(P.centroid)).norm(), 0, 1e-9) << k;
    for (size_t i = 0; i < P.vertices.size(); ++i) {
      const auto it = std::lower_bound(Q.vertices.begin(), Q.vertices.end(), mirror[P.vertices[i]]);
      ASSERT_TRUE(it != Q.vertices.end() && *it == mirror[P.vertices[i]])
          << "patch " << k << " vertex " << P.vertices[i];
      const size_t j = it - Q.vertices.begin();
      EXPECT_NEAR(Q.weight[j], P.weight[i], 1e-12);
      EXPECT_LT((Vec3(Q.mean.row(j).transpose()) - M(P.mean.row(i).transpose())).norm(), 1e-9);
      for (int c = 0; c < m.modes; ++c)
        EXPECT_LT((Vec3(Q.modes.block<3, 1>(3 * j, c)) - M(P.modes.block<3, 1>(3 * i, c))).norm(), 1e-12);
    }
  }
  std::printf("symmetric layout: %d patches in %d mirror pairs and %d on the midline\n", K, pairs / 2, midline);
  EXPECT_GT(pairs, K / 2);
  EXPECT_GT(midline, 0);

  // Samples in mirror pairs: (vertex, patch) <-> (mirror vertex, partner patch), with the same
  // weights; their thickness and bone-to-skin direction as symmetric as the bone under them.
  std::map<std::pair<int, int>, const AnatomicalSample*> at;
  for (const AnatomicalSample& a : m.samples) at[{a.vertex, a.patch}] = &a;
  std::vector<double> thickness;
  double weight = 0, subspace = 0;
  for (const AnatomicalSample& a : m.samples) {
    auto it = at.find({mirror[a.vertex], m.patch_mirror[a.patch]});
    ASSERT_TRUE(it != at.end()) << "sample at vertex " << a.vertex << " of patch " << a.patch << " has no mirror";
    const AnatomicalSample& b = *it->second;
    EXPECT_EQ(a.bone, b.bone);
    thickness.push_back(std::abs(a.thickness - b.thickness));
    weight = std::max(weight, std::abs(a.weight - b.weight) / a.weight);
    subspace = std::max(subspace, (a.d_thickness - b.d_thickness).cwiseAbs().maxCoeff());
  }
  std::sort(thickness.begin(), thickness.end());
  const double median = thickness[thickness.size() / 2], p95 = thickness[thickness.size() * 95 / 100];
  std::printf(
      "sample pairs: thickness apart by median %.4f, 95th percentile %.4f, at most %.3f mm; weight within %.1e "
      "(relative); d_thickness within %.4f mm\n",
      median, p95, thickness.back(), weight, subspace);
  EXPECT_LT(weight, 1e-12);
  // The bone under a pair is not: measured median 0.028, 95th percentile 0.45, at most 0.9 mm,
  // where the mean skull's mirror image is farthest from it (up to 4.8 mm, in its cavities).
  EXPECT_LT(median, 0.05);
  EXPECT_LT(p95, 1.0);

  // The bones as surfaces: each mean bone vertex's mirror image against the mean bone.
  BuildOptions o;
  o.patches = 40;
  o.holdout = kHoldout;
  o.symmetric = false;
  auto asym = build_model(*corpus_, o);
  ASSERT_TRUE(asym.ok()) << asym.error();
  EXPECT_TRUE(asym->patch_mirror.empty());
  auto bone_asymmetry = [&](const BoneModel& b) {
    const TriangleBvh bvh(b.mean, b.triangles);
    double sum = 0;
    for (const Vec3& v : b.mean) sum += bvh.closest(M(v)).distance;
    return sum / b.mean.size();
  };
  for (auto [sb, ab] : {std::pair{&m.skull, &asym->skull}, std::pair{&m.jaw, &asym->jaw}}) {
    const double s = bone_asymmetry(*sb), a = bone_asymmetry(*ab);
    std::printf("%s mean: its mirror image %.4f mm from it on average; asymmetric build %.4f mm\n", sb->name.c_str(), s,
                a);
    EXPECT_LT(s, 0.5 * a) << sb->name;
  }
  std::printf("asymmetric build: mean face asymmetric by up to %.3f mm\n", asymmetry(asym->mean_face));
  EXPECT_GT(asymmetry(asym->mean_face), 0.1);
}

TEST_F(ModelTest, PatchesCoverOverlapAndAreAdjacentBothWays) {
  const Model& m = *model_;
  ASSERT_EQ(m.patches.size(), 40u);
  std::vector<double> weight(m.mean_face.size(), 0.0);
  std::vector<int> count(m.mean_face.size(), 0);
  for (const Patch& p : m.patches)
    for (size_t i = 0; i < p.vertices.size(); ++i) {
      weight[p.vertices[i]] += p.weight[i];
      count[p.vertices[i]]++;
    }
  int shared = 0;
  for (size_t v = 0; v < weight.size(); ++v) {
    EXPECT_GE(count[v], 1) << "vertex " << v << " is in no patch";
    EXPECT_NEAR(weight[v], 1.0, 1e-9);
    shared += count[v] >= 2;
  }
  EXPECT_GT(shared, static_cast<int>(weight.size() / 10));  // a real band, not a seam
  for (size_t k = 0; k < m.patches.size(); ++k) {
    const Patch& p = m.patches[k];
    EXPECT_FALSE(p.neighbours.empty()) << "patch " << k;
    for (int j : p.neighbours) {
      const auto& q = m.patches[j].neighbours;
      EXPECT_TRUE(std::binary_search(q.begin(), q.end(), static_cast<int>(k))) << k << " -> " << j;
      // Neighbours really share vertices.
      std::vector<int> common;
      std::set_intersection(p.vertices.begin(), p.vertices.end(), m.patches[j].vertices.begin(),
                            m.patches[j].vertices.end(), std::back_inserter(common));
      EXPECT_FALSE(common.empty());
    }
  }
}

TEST_F(ModelTest, FiveModesCaptureMostOfEachPatchsVariance) {
  double mean = 0;
  for (const Patch& p : model_->patches) {
    mean += p.variance_captured / model_->patches.size();
    EXPECT_GT(p.variance_captured, 0.3);
    // Modes are orthonormal.
    Eigen::MatrixXd I = p.modes.transpose() * p.modes;
    EXPECT_LT((I - Eigen::MatrixXd::Identity(I.rows(), I.cols())).norm(), 1e-8);
  }
  EXPECT_GE(mean, 0.5);
}

TEST_F(ModelTest, TrainingFacesAreReconstructedFromTheirPatchProjections) {
  // Documented bound (docs/model.md): under 1.2 mm RMS for every training subject with 40
  // patches of 5 modes on this coarse face.
  double worst = 0;
  for (size_t s = 0; s < model_->training_ids.size(); ++s) {
    auto r = reconstruct_from_patches(*model_, corpus_->subjects[s].face);
    worst = std::max(worst, rms(r, corpus_->subjects[s].face));
  }
  EXPECT_LT(worst, 1.2);
  // And the mean face alone is far worse, so the bases carry the shape.
  double mean_err = 0;
  for (size_t s = 0; s < model_->training_ids.size(); ++s)
    mean_err += rms(model_->mean_face, corpus_->subjects[s].face);
  EXPECT_GT(mean_err / model_->training_ids.size(), 4 * worst);
}

TEST_F(ModelTest, BonePcaReconstructsHeldOutBonesBetterThanTheMean) {
  ASSERT_EQ(model_->holdout_ids.size(), size_t(kHoldout));
  for (const BoneModel* b : {&model_->skull, &model_->jaw}) {
    Pca p;
    p.mean.resize(3 * b->mean.size());
    for (size_t i = 0; i < b->mean.size(); ++i) p.mean.segment<3>(3 * i) = b->mean[i];
    p.modes = b->modes;
    for (int h = 0; h < kHoldout; ++h) {
      const auto& subject = corpus_->subjects[corpus_->subjects.size() - kHoldout + h];
      const auto& truth = b->name == "skull" ? subject.skull : subject.jaw;
      Eigen::VectorXd x(3 * truth.size());
      for (size_t i = 0; i < truth.size(); ++i) x.segment<3>(3 * i) = truth[i];
      Eigen::VectorXd rec = p.mean + p.modes * project(p, x);
      double err_model = std::sqrt((rec - x).squaredNorm() / truth.size());
      double err_mean = std::sqrt((p.mean - x).squaredNorm() / truth.size());
      EXPECT_LT(err_model, 0.8 * err_mean) << b->name << " " << subject.id;
    }
  }
}

TEST_F(ModelTest, AnatomicalSamplesLieOverBoneWithPlausibleThickness) {
  ASSERT_GT(model_->samples.size(), 900u);  // 997 (sites on one side, mirrored), 1,0xx before
  // Each sample is the mean face's vertex seen from the mean bone: its point on the bone plus
  // its thickness along its bone-to-skin direction lands on the vertex (the rest face has
  // E_A = 0) along a unit direction. (The builder keeps samples between
  // 0.5 mm and max_sample_thickness_mm, so a bound on the thickness alone could not fail.)
  const BoneState bones = rest_bones(*model_);
  double mean = 0, worst = 0;
  for (const AnatomicalSample& a : model_->samples) {
    EXPECT_EQ(model_->patches[a.patch].vertices[a.local], a.vertex);
    Vec3 b, n;
    sample_on_bone(a, a.bone == 0 ? model_->skull : model_->jaw, a.bone == 0 ? bones.skull : bones.jaw, &b, &n);
    worst = std::max(worst, (b + a.thickness * n - model_->mean_face[a.vertex]).norm());
    EXPECT_NEAR(n.norm(), 1.0, 1e-9);
    mean += a.thickness / model_->samples.size();
  }
  EXPECT_LT(worst, 1e-6) << "mm: a sample's bone point + thickness x direction missed its vertex";
  // Facial soft tissue over bone is about 4-15 mm on average (forehead thinner, cheeks thicker).
  EXPECT_GT(mean, 4.0);
  EXPECT_LT(mean, 15.0);
}

// E_A weighs skin area, not samples (docs/design.md#anatomy-weight): every 4th vertex instead of
// every 8th doubles the samples but not the skin they stand for, and a nose drag meets the same
// resistance. With every sample weighing 1 (the models before the weights) it does not.
TEST_F(ModelTest, TheAnatomyIsAsStiffAtEverySamplingStep) {
  BuildOptions o = fixture_options();
  o.sample_stride = 4;
  auto dense = build_model(*corpus_, o);
  ASSERT_TRUE(dense.ok()) << dense.error();
  auto area = [](const Model& m) {
    double a = 0;
    for (const AnatomicalSample& s : m.samples) a += s.weight * kAnatomyUnitArea;
    return a;
  };
  EXPECT_GT(dense->samples.size(), 1.7 * model_->samples.size());
  EXPECT_NEAR(area(*dense) / area(*model_), 1.0, 0.05) << area(*dense) << " against " << area(*model_) << " mm^2";
  // How far the nose tip follows a 10 mm drag held by 5% of the vertices beyond 40 mm, at the
  // direct mode's weights with E_A everywhere.
  auto follow = [](const Model& m) {
    const int tip = m.landmarks.at("nose_tip");
    ConstraintSet c;
    c.positions.push_back({tip, m.mean_face[tip] + Vec3(0, 0, 10), 1.0});
    for (size_t v = 0; v < m.mean_face.size(); v += 20)
      if ((m.mean_face[v] - m.mean_face[tip]).norm() > 40)
        c.positions.push_back({static_cast<int>(v), m.mean_face[v], 1.0});
    c.weights = {0, 30, 0.8, 500, 1e-3};
    auto params = rest_params(m);
    GaussNewtonSolver solver;
    auto rep = solver.solve(m, rest_bones(m), c, &params, {});
    EXPECT_TRUE(rep.ok()) << rep.error();
    return (blend(m, params)[tip] - m.mean_face[tip]).z();
  };
  auto uniform = [](Model m) {
    for (AnatomicalSample& s : m.samples) s.weight = 1;
    return m;
  };
  const double sparse_follow = follow(*model_), dense_follow = follow(*dense);
  const double sparse_uniform = follow(uniform(*model_)), dense_uniform = follow(uniform(*dense));
  std::printf(
      "nose tip follows a 10 mm drag: every 8th vertex %.3f mm, every 4th %.3f; uniform weights %.3f and %.3f\n",
      sparse_follow, dense_follow, sparse_uniform, dense_uniform);
  // Measured 0.88 against 0.45 with uniform weights: twice the samples still hold a little more
  // (where one stride leaves a patch's direction unsampled the other may not), but E_A no longer
  // stiffens with the sample count. With the bone-point subspace the ratio was within 0.1: the
  // bone points' freedom softened every sample alike.
  EXPECT_NEAR(dense_follow / sparse_follow, 1.0, 0.15) << dense_follow << " against " << sparse_follow << " mm";
  EXPECT_LT(dense_uniform / sparse_uniform, 0.9) << dense_uniform << " against " << sparse_uniform << " mm (uniform)";
  EXPECT_LT(std::abs(1 - dense_follow / sparse_follow), 0.3 * std::abs(1 - dense_uniform / sparse_uniform));
}

// The anatomical subspace against the subjects it was fitted to (docs/model.md#anatomy): a
// training subject's patch coefficients carry each sample's thickness from the mean's towards
// the subject's own (measured on its own face and bones), explaining a share of their spread
// over the subjects that the mean alone leaves. The model leaves the bone points to the bone
// (B = 0); built with the bone-point subspace, the coefficients carry the bone points too.
TEST_F(ModelTest, TheAnatomicalSubspaceCarriesTheTrainingSubjectsThicknesses) {
  const Model& subspace = bone_point_subspace_model();
  ASSERT_FALSE(subspace.samples.empty());
  for (const Model* model : {static_cast<const Model*>(model_), &subspace}) {
    const Model& m = *model;
    double thick_mean = 0, thick_sub = 0, point_mean = 0, point_sub = 0;
    for (size_t s = 0; s < m.training_ids.size(); ++s) {
      const CorpusSubject& subject = corpus_->subjects[s];
      std::vector<Eigen::VectorXd> alpha(m.patches.size());
      for (size_t k = 0; k < m.patches.size(); ++k) {
        Eigen::Matrix3d R;
        Vec3 t;
        alpha[k] = patch_fit(m.patches[k], subject.face, &R, &t);
      }
      for (const AnatomicalSample& a : m.samples) {
        Vec3 b, n, b0, n0;
        sample_on_bone(a, a.bone == 0 ? m.skull : m.jaw, a.bone == 0 ? subject.skull : subject.jaw, &b, &n);
        sample_on_bone(a, a.bone == 0 ? m.skull : m.jaw, a.bone == 0 ? m.skull.mean : m.jaw.mean, &b0, &n0);
        const double thickness = (subject.face[a.vertex] - b).dot(n);
        thick_mean += std::pow(thickness - a.thickness, 2);
        thick_sub += std::pow(thickness - a.thickness - a.d_thickness.dot(alpha[a.patch]), 2);
        point_mean += (b - b0).squaredNorm();
        point_sub += (b - b0 - a.d_point * alpha[a.patch]).squaredNorm();
      }
    }
    const double n = double(m.training_ids.size() * m.samples.size());
    const double t0 = std::sqrt(thick_mean / n), t1 = std::sqrt(thick_sub / n);
    const double p0 = std::sqrt(point_mean / n), p1 = std::sqrt(point_sub / n);
    const bool points = model != model_;
    std::printf(
        "%s: training subjects' thickness %.3f mm RMS from the mean's, %.3f from the subspace's; bone point "
        "%.3f and %.3f mm\n",
        points ? "bone-point subspace" : "the model", t0, t1, p0, p1);
    EXPECT_LT(t1, 0.75 * t0);             // measured 0.49 (1.81 -> 0.89 mm) with the bone-point subspace
    if (points) EXPECT_LT(p1, 0.6 * p0);  // measured 0.38 (7.87 -> 2.99 mm)
    else EXPECT_EQ(p1, p0);
  }
}

// Each vertex with one near its mirror image, and almost all both ways (mirror[mirror[v]] == v:
// a symmetric drag's two regions, the expressions' left and right shapes).
TEST_F(ModelTest, MirrorMapPairsLeftAndRight) {
  const Model& m = *model_;
  int exact = 0, both_ways = 0;
  for (size_t v = 0; v < m.mean_face.size(); ++v) {
    both_ways += m.mirror[m.mirror[v]] == static_cast<int>(v);
    const Vec3 q(-m.mean_face[v].x(), m.mean_face[v].y(), m.mean_face[v].z());
    exact += (m.mean_face[m.mirror[v]] - q).norm() < 1.0;
    EXPECT_LT((m.mean_face[m.mirror[v]] - q).norm(), 5.0);
  }
  EXPECT_GT(exact, static_cast<int>(0.95 * m.mean_face.size()));
  std::printf("mirror map: %d of %zu vertices paired both ways\n", both_ways, m.mean_face.size());
  EXPECT_GT(both_ways, static_cast<int>(0.995 * m.mean_face.size()));
  EXPECT_GT(m.mean_face[m.landmarks.at("eye_outer_l")].x(), 0);
  EXPECT_EQ(m.mirror[m.landmarks.at("eye_outer_l")], m.landmarks.at("eye_outer_r"));
}

TEST_F(ModelTest, FileRoundTripsBitExactlyAndRejectsDamage) {
  const std::string bytes = model_bytes(*model_);
  auto back = model_from_bytes(bytes, "m");
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(model_bytes(*back), bytes);
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x5a;
  auto bad = model_from_bytes(flipped, "m");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("checksum"), std::string::npos) << bad.error();
  auto cut = model_from_bytes(bytes.substr(0, bytes.size() * 2 / 3), "m");
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.error().find("truncated"), std::string::npos) << cut.error();
  std::string magic = bytes;
  magic[0] = 'X';
  auto wrong = model_from_bytes(magic, "m");
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.error().find("magic"), std::string::npos);
  std::string version = bytes;
  version[8] = 99;
  auto newer = model_from_bytes(version, "m");
  ASSERT_FALSE(newer.ok());
  EXPECT_NE(newer.error().find("version 99"), std::string::npos) << newer.error();
}

// The samples' weights (AWGT) travel with the model; a bad one is refused with one line naming
// the section, and a file without the section (written before it) loads with every weight 1.
TEST_F(ModelTest, AnatomicalWeightsRoundTripAndBadOnesAreRefused) {
  Model m = *model_;
  m.samples[3].weight = 2.5;
  auto back = model_from_bytes(model_bytes(m), "m");
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->samples[3].weight, 2.5);
  EXPECT_EQ(back->samples[4].weight, model_->samples[4].weight);
  for (double bad : {0.0, -1.0, std::nan(""), 1e7}) {
    m.samples[3].weight = bad;
    auto refused = model_from_bytes(model_bytes(m), "m");
    ASSERT_FALSE(refused.ok()) << bad;
    EXPECT_NE(refused.error().find("anatomical sample 3"), std::string::npos) << refused.error();
    EXPECT_NE(refused.error().find("AWGT"), std::string::npos) << refused.error();
  }
  std::string bytes = model_bytes(*model_);
  const size_t tag = bytes.find("AWGT");
  ASSERT_NE(tag, std::string::npos);
  bytes[tag + 3] = 'X';  // a tag this build does not know: skipped
  const uint32_t crc = uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), uInt(bytes.size() - 4)));
  std::memcpy(&bytes[bytes.size() - 4], &crc, 4);
  auto older = model_from_bytes(bytes, "m");
  ASSERT_TRUE(older.ok()) << older.error();
  for (const AnatomicalSample& a : older->samples) ASSERT_EQ(a.weight, 1.0);
}

// Format 1 (before texture coordinates and helpers) still loads, without them.
TEST_F(ModelTest, VersionOneFilesStillLoadWithoutUvsOrHelpers) {
  Model old = *model_;
  old.uv.clear();
  old.helpers.clear();
  old.character = CharacterRig{};  // format 3: the eyes of a character are the helpers'
  std::string bytes = model_bytes(old);
  EXPECT_EQ(bytes.find("UVCO"), std::string::npos);
  const uint32_t one = 1;
  std::memcpy(&bytes[8], &one, 4);
  const uint32_t crc = uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), uInt(bytes.size() - 4)));
  std::memcpy(&bytes[bytes.size() - 4], &crc, 4);
  auto back = model_from_bytes(bytes, "m");
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_TRUE(back->uv.empty());
  EXPECT_TRUE(back->helpers.empty());
  EXPECT_EQ(back->mean_face.size(), model_->mean_face.size());
  // And the current format carries both.
  auto now = model_from_bytes(model_bytes(*model_), "m");
  ASSERT_TRUE(now.ok()) << now.error();
  EXPECT_EQ(now->uv.size(), model_->mean_face.size());
  EXPECT_EQ(now->helpers.size(), model_->helpers.size());
}

// MakeHuman's texture coordinates and helpers come through the corpus into the model: one UV
// per face vertex inside the texture, and the eyes behind the eyelids on their own side, the
// teeth behind the lips.
TEST_F(ModelTest, TemplateUvsAndHelpersReachTheModel) {
  const Model& m = *model_;
  ASSERT_EQ(m.uv.size(), m.mean_face.size());
  for (const Vec2& t : m.uv) {
    EXPECT_GE(t.minCoeff(), 0.0);
    EXPECT_LE(t.maxCoeff(), 1.0);
  }
  std::map<std::string, Vec3> centre;
  for (const HelperMesh& h : m.helpers) {
    EXPECT_EQ(h.uv.size(), h.V.size()) << h.name;
    EXPECT_EQ(h.anchors.size(), size_t(kHelperAnchorCount)) << h.name;
    Vec3 c = Vec3::Zero();
    for (const Vec3& v : h.V) c += v / double(h.V.size());
    centre[h.name] = c;
  }
  ASSERT_EQ(centre.size(), 5u);
  for (const char* n : {"eye_l", "eye_r", "teeth_upper", "teeth_lower", "tongue"}) EXPECT_TRUE(centre.count(n)) << n;
  const auto lm = [&](const char* n) { return m.mean_face[m.landmarks.at(n)]; };
  const Vec3 eye_l = 0.5 * (lm("eye_outer_l") + lm("eye_inner_l"));
  const Vec3 eye_r = 0.5 * (lm("eye_outer_r") + lm("eye_inner_r"));
  EXPECT_GT(centre["eye_l"].x(), 10);
  EXPECT_LT(centre["eye_r"].x(), -10);
  EXPECT_LT((centre["eye_l"] - eye_l).norm(), 20) << centre["eye_l"].transpose() << " vs " << eye_l.transpose();
  EXPECT_LT((centre["eye_r"] - eye_r).norm(), 20);
  EXPECT_LT(centre["eye_l"].z(), eye_l.z());
  EXPECT_LT(centre["teeth_upper"].z(), lm("upper_lip").z());
  EXPECT_LT((centre["teeth_upper"] - lm("upper_lip")).norm(), 45);  // the arch's centroid lies behind the incisors
  EXPECT_LT(centre["teeth_lower"].y(), centre["teeth_upper"].y());
  // The teeth and tongue lie inside the closed skin, the lower incisors' tips too: placed by the
  // lips' similarity alone, they lay 0.04 mm under it on this fixture and came through the skin
  // under the lower lip on the default model (a white sliver in every render of its face).
  const ClosedSkin skin(m.mean_face, m.faces);
  for (const HelperMesh& h : m.helpers) {
    if (h.bone == kFollowsSkin) continue;
    double least = 1e9;
    for (const Vec3& p : h.V) least = std::min(least, skin.signed_depth(p));
    std::printf("%s: at least %.2f mm inside the mean face\n", h.name.c_str(), least);
    EXPECT_GT(least, 0.5) << h.name;
  }
}

// A count that overflows count * item size (2^62 vertices of 24 bytes: 0 mod 2^64) with a valid
// checksum: refused as truncated before anything is allocated, not a 2^62-element vector.
TEST_F(ModelTest, HostileCountsAreRefusedBeforeAllocating) {
  std::string bytes = model_bytes(*model_);
  const size_t mesh = bytes.find("MESH");
  ASSERT_NE(mesh, std::string::npos);
  const uint64_t count = 1ull << 62;
  std::memcpy(&bytes[mesh + 12], &count, 8);  // the face's vertex count: tag, section size, then it
  const uint32_t crc = uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), uInt(bytes.size() - 4)));
  std::memcpy(&bytes[bytes.size() - 4], &crc, 4);
  auto bad = model_from_bytes(bytes, "m");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().rfind("m: ", 0), 0u) << bad.error();  // one line naming the file
  EXPECT_EQ(bad.error().find('\n'), std::string::npos) << bad.error();
}

// A matrix of 0 rows and 2^40 columns passes every check on its product (0 bytes to read):
// the reader must refuse it before it loops over the columns (found by fuzz_model as a timeout).
TEST_F(ModelTest, AnEmptyMatrixWithAHugeDimensionIsRefused) {
  std::string bytes = model_bytes(*model_);
  const size_t ptch = bytes.find("PTCH");
  ASSERT_NE(ptch, std::string::npos);
  const Patch& p = model_->patches[0];
  // Tag and section size, the patch count, then patch 0: its vertices, weights, neighbours and
  // centroid, then the mean's rows and columns.
  size_t at = ptch + 12 + 8;
  at += 8 + 4 * p.vertices.size();
  at += 8 + 8 * p.weight.size();
  at += 8 + 4 * p.neighbours.size();
  at += 8 + 24;
  uint64_t rows = 0, cols = 0;
  std::memcpy(&rows, &bytes[at], 8);
  std::memcpy(&cols, &bytes[at + 8], 8);
  ASSERT_EQ(rows, p.vertices.size());  // the offsets above are right
  ASSERT_EQ(cols, 3u);
  rows = 0;
  cols = 1ull << 40;
  std::memcpy(&bytes[at], &rows, 8);
  std::memcpy(&bytes[at + 8], &cols, 8);
  const uint32_t crc = uint32_t(crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), uInt(bytes.size() - 4)));
  std::memcpy(&bytes[bytes.size() - 4], &crc, 4);
  auto bad = model_from_bytes(bytes, "m");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().rfind("m: ", 0), 0u) << bad.error();
}

TEST_F(ModelTest, SubdivideOneQuadruplesTheFaceAndStillBuilds) {
  BuildOptions o;
  o.patches = 40;
  o.subdivide = 1;
  auto m = build_model(*corpus_, o);
  ASSERT_TRUE(m.ok()) << m.error();
  const double ratio = double(m->mean_face.size()) / model_->mean_face.size();
  EXPECT_GT(ratio, 3.5);
  EXPECT_LT(ratio, 4.5);
  EXPECT_EQ(m->landmarks.at("nose_tip"), model_->landmarks.at("nose_tip"));
  ASSERT_EQ(m->uv.size(), m->mean_face.size());  // the texture coordinates refine with the face
  for (const Vec2& t : m->uv) EXPECT_TRUE(t.minCoeff() >= 0 && t.maxCoeff() <= 1);
  double mean = 0;
  for (const Patch& p : m->patches) mean += p.variance_captured / m->patches.size();
  EXPECT_GE(mean, 0.5);
}

TEST(ModelBuildErrorsTest, BadOptionsAreRejected) {
  auto c = read_corpus(TEST_CORPUS_DIR);
  ASSERT_TRUE(c.ok());
  BuildOptions o;
  o.patches = 0;
  EXPECT_NE(build_model(*c, o).error().find("--patches"), std::string::npos);
  o = {};
  o.modes = 100;
  EXPECT_NE(build_model(*c, o).error().find("--modes"), std::string::npos);
  o = {};
  o.holdout = 24;
  EXPECT_NE(build_model(*c, o).error().find("--holdout"), std::string::npos);
  EXPECT_FALSE(read_corpus("/nonexistent/corpus").ok());
}

// The generator knows which targets it mixed, so the direction that age, gender and BMI
// truly drive is computable; the model's recovered directions must point the same way.
TEST(SemanticTruthTest, RecoveredDirectionsPointWhereTheGeneratorMoved) {
  auto config = load_corpus_config(std::filesystem::path(FACESCULPT_ASSETS_DIR) / "stand_in_corpus.json");
  ASSERT_TRUE(config.ok());
  // Regression needs subjects: 20 would leave the age slope to chance among ~200 random
  // detail sliders. 96 subjects, in memory.
  CorpusOptions co;
  co.data_dir = testing::data_dir();
  co.subjects = 96;
  co.seed = 21;
  co.config = *config;
  auto corpus = build_corpus(co);
  ASSERT_TRUE(corpus.ok()) << corpus.error();
  auto head = crop_makehuman_head(co.data_dir);
  ASSERT_TRUE(head.ok());
  auto cat = load_catalog(co.data_dir, *head, *config);
  ASSERT_TRUE(cat.ok());
  CorpusData data;
  data.face_F = corpus->face_F;
  data.skull_F = corpus->skull_F;
  data.jaw_F = corpus->jaw_F;
  for (const auto& l : corpus->landmarks) data.landmarks[l.name] = l.vertex;
  for (size_t s = 0; s < corpus->draws.size(); ++s) {
    const auto& l = corpus->draws[s].labels;
    data.subjects.push_back(
        {l.id, l.age, l.male, l.dominant, l.bmi, corpus->face[s], corpus->skull[s], corpus->jaw[s]});
  }
  BuildOptions o;
  o.patches = 40;
  auto model = build_model(data, o);
  ASSERT_TRUE(model.ok()) << model.error();

  // The label-driven part of each subject's skin: the macro and BMI targets it mixed, and the
  // generator's thickness offset. The truth is the same estimator as the builder's, applied to
  // that part alone; the builder sees it buried under ~200 random detail sliders.
  const size_t nv = head->skin.V.size(), S = corpus->draws.size();
  std::vector<std::vector<Vec3>> g(S, std::vector<Vec3>(nv, Vec3::Zero()));
  for (size_t s = 0; s < S; ++s) {
    const auto& draw = corpus->draws[s];
    std::vector<double> w(cat->targets.size(), 0.0);
    add_macro_weights(*cat, draw.labels, &w);
    add_bmi_weights(*cat, draw.labels, &w);
    for (size_t t = 0; t < w.size(); ++t)
      if (w[t] != 0)
        for (size_t v = 0; v < nv; ++v) g[s][v] += w[t] * cat->targets[t].delta[v];
    for (size_t v = 0; v < nv; ++v) g[s][v] += draw.thickness_factor * corpus->thickness_basis[v];
  }
  auto slope = [&](const std::function<double(const SubjectLabels&)>& x) {
    double xm = 0, sxx = 0;
    for (const auto& d : corpus->draws) xm += x(d.labels) / S;
    std::vector<Vec3> out(nv, Vec3::Zero());
    for (size_t s = 0; s < S; ++s) {
      double dx = x(corpus->draws[s].labels) - xm;
      sxx += dx * dx;
      for (size_t v = 0; v < nv; ++v) out[v] += dx * g[s][v];
    }
    for (Vec3& o : out) o /= sxx;
    return out;
  };
  const auto age = slope([](const SubjectLabels& l) { return l.age; });
  const auto bmi = slope([](const SubjectLabels& l) { return l.bmi; });
  std::vector<Vec3> gender(nv, Vec3::Zero());
  for (size_t s = 0; s < S; ++s)
    for (size_t v = 0; v < nv; ++v) gender[v] += g[s][v] * (corpus->draws[s].labels.male ? 2.0 : -2.0) / S;
  auto recovered = [&](const std::string& name) {
    for (const auto& s : model->semantics)
      if (s.name == name) return s.face;
    return std::vector<Vec3>();
  };
  const auto& P = model->mean_face;
  auto c = [&](const std::vector<Vec3>& r, const std::vector<Vec3>& t) {
    return cosine(without_rigid(r, P), without_rigid(t, P));
  };
  const double c_age = c(recovered("age"), age), c_bmi = c(recovered("bmi"), bmi),
               c_gender = c(recovered("gender"), gender);
  std::printf("cosines with the generator's truth: age %.3f, bmi %.3f, gender %.3f\n", c_age, c_bmi, c_gender);
  // Measured (docs/model.md): age 0.93, BMI 0.82, gender 0.98. BMI is the lowest: the
  // generator clamps soft tissue to [-50%, +100%] of its thickness, which the truth ignores.
  EXPECT_GT(c_age, 0.85);
  EXPECT_GT(c_bmi, 0.75);
  EXPECT_GT(c_gender, 0.85);
}

TEST(ModelCliTest, BuildThenInfoJson) {
  auto dir = testing::fresh_temp_dir("model-cli");
  const auto model = dir / "m.fsm";
  std::string cmd = std::string(FACESCULPT_BINARY) + " build --quiet --patches 30 --holdout 2 --corpus " +
                    TEST_CORPUS_DIR + " --out " + model.string() + " > " + (dir / "out.txt").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  cmd = std::string(FACESCULPT_BINARY) + " info --json " + model.string() + " > " + (dir / "info.json").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(dir / "info.json");
  auto j = nlohmann::json::parse(in);
  for (const char* key :
       {"format_version", "vertices", "faces", "patches", "modes", "patch_variance_captured", "vertices_per_patch",
        "overlap_vertices", "anatomical_samples", "skull_vertices", "jaw_vertices", "bone_modes", "semantic_features",
        "landmarks", "holdout_ids", "corpus_subjects"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["patches"], 30);
  EXPECT_GT(j["anatomical_sample_weight"]["min"].get<double>(), 0);
  EXPECT_GT(j["anatomical_area_mm2"].get<double>(), 20000);  // the skin over bone: a few hundred cm^2
  EXPECT_EQ(j["holdout_ids"].size(), 2u);
  EXPECT_EQ(j["corpus_subjects"], 24);
  ASSERT_EQ(j["expressions"].size(), 53u);  // the fixture corpus carries the ICT expressions
  EXPECT_EQ(j["expressions"][0], "browDown_L");
  // A sampling step out of range is refused with the option named, and nothing is written.
  cmd = std::string(FACESCULPT_BINARY) + " build --quiet --sample-stride 0 --corpus " + TEST_CORPUS_DIR + " --out " +
        (dir / "none.fsm").string() + " 2> " + (dir / "stride.txt").string();
  EXPECT_NE(std::system(cmd.c_str()), 0);
  {
    std::ifstream e(dir / "stride.txt");
    std::string first;
    std::getline(e, first);
    EXPECT_NE(first.find("--sample-stride"), std::string::npos) << first;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "none.fsm"));
  // So are eval's rounds of bone inference, before any work.
  cmd = std::string(FACESCULPT_BINARY) + " eval --quiet --bone-rounds 0 --model " + model.string() + " --corpus " +
        TEST_CORPUS_DIR + " 2> " + (dir / "rounds.txt").string();
  EXPECT_NE(std::system(cmd.c_str()), 0);
  {
    std::ifstream e(dir / "rounds.txt");
    std::string first;
    std::getline(e, first);
    EXPECT_NE(first.find("--bone-rounds"), std::string::npos) << first;
  }
  // An existing model is not overwritten without --force; a damaged one is refused by info.
  cmd = std::string(FACESCULPT_BINARY) + " build --quiet --corpus " + TEST_CORPUS_DIR + " --out " + model.string() +
        " 2> /dev/null";
  EXPECT_NE(std::system(cmd.c_str()), 0);
  std::filesystem::resize_file(model, std::filesystem::file_size(model) - 100);
  cmd = std::string(FACESCULPT_BINARY) + " info " + model.string() + " 2> " + (dir / "err.txt").string();
  EXPECT_NE(std::system(cmd.c_str()), 0);
  std::ifstream err(dir / "err.txt");
  std::string line;
  std::getline(err, line);
  EXPECT_NE(line.find("truncated"), std::string::npos) << line;
  std::filesystem::remove_all(dir);
}

TEST_F(ModelTest, EvalReproducesHeldOutFacesBetterWithMoreTargets) {
  auto rows = evaluate_model(*model_, *corpus_);
  ASSERT_TRUE(rows.ok()) << rows.error();
  // Per task: 5 methods, then mean and inferred bones for skull and jaw; and the bones from the
  // held-out skin itself.
  ASSERT_EQ(rows->size(), 3u * (5 + 4) + 2);
  std::map<std::string, std::map<std::string, double>> e;
  for (const auto& r : *rows) {
    EXPECT_EQ(r.subjects, kHoldout);
    EXPECT_LE(r.rms_mm_mean, r.rms_mm_max);
    e[r.method][r.task] = r.rms_mm_mean;
  }
  // The mean face alone, for scale.
  double mean_only = 0;
  for (int h = 0; h < kHoldout; ++h)
    mean_only += rms(model_->mean_face, corpus_->subjects[corpus_->subjects.size() - kHoldout + h].face) / kHoldout;
  for (const char* m : {"alm", "alm_inferred_bones", "alm_no_anatomy", "global_pca", "laplacian"}) {
    std::printf("%-18s dense %.3f, landmarks %.3f, random50 %.3f mm (the mean face %.3f)\n", m, e[m]["dense"],
                e[m]["landmarks"], e[m]["random50"], mean_only);
    EXPECT_LT(e[m]["dense"], e[m]["landmarks"]) << m;  // more targets, closer
    // Held to the mean bones, the ALM's skin keeps its thickness over them, and these held-out
    // subjects' bones lie 6.8 (skull) and 7.8 mm (jaw) from the mean: it beats the mean face
    // (measured 0.58 of it) but reaches the face only with its own bones, inferred (0.28).
    EXPECT_LT(e[m]["dense"], (std::string(m) == "alm" ? 0.75 : 0.5) * mean_only) << m;
  }
  EXPECT_LT(e["laplacian"]["dense"], 0.05);            // free-form editing hits dense targets exactly
  EXPECT_LT(e["alm_no_anatomy"]["dense"], 1.5);        // the ALM's patches can express unseen faces
  EXPECT_LT(e["global_pca"]["landmarks"], mean_only);  // a prior fills in from a few points
  // Bones inferred with the skin: closer to the subject's own than the mean bones, from the ALM's
  // dense fill-in and more so from the skin itself; and the dense fill-in closer for them.
  for (const char* bone : {"skull", "jaw"}) {
    const std::string dense = std::string(bone) + "_from_dense", skin = std::string(bone) + "_from_skin";
    std::printf("%s: mean bones %.2f mm, inferred from the ALM's dense fit %.2f mm, from the skin %.2f mm\n", bone,
                e["mean_bones"][dense], e["inferred_bones"][dense], e["inferred_bones"][skin]);
    EXPECT_LT(e["inferred_bones"][dense], 0.9 * e["mean_bones"][dense]) << bone;  // measured 0.75 and 0.84
    EXPECT_LT(e["inferred_bones"][skin], e["inferred_bones"][dense]) << bone;
  }
  EXPECT_LT(e["alm_inferred_bones"]["dense"], 0.75 * e["alm"]["dense"]);  // measured 0.47
}

// The joint solve of skin and bones has converged in the editor's rounds: re-linearizing the
// bones twice as often moves the bones inferred from the dense fill-in by a small part of what
// inferring them moved them (from the mean bones).
TEST_F(ModelTest, TheEditorsJointRoundsHaveConvergedTheInferredBones) {
  auto once = evaluate_model(*model_, *corpus_, {}, kJointRounds),
       twice = evaluate_model(*model_, *corpus_, {}, 2 * kJointRounds);
  ASSERT_TRUE(once.ok()) << once.error();
  ASSERT_TRUE(twice.ok()) << twice.error();
  std::map<std::string, double> e1, e2;
  for (const auto& r : *once) e1[r.method + "/" + r.task] = r.rms_mm_mean;
  for (const auto& r : *twice) e2[r.method + "/" + r.task] = r.rms_mm_mean;
  for (const char* bone : {"skull", "jaw"}) {
    const std::string dense = std::string("inferred_bones/") + bone + "_from_dense";
    const std::string mean = std::string("mean_bones/") + bone + "_from_dense";
    std::printf("%s from the dense fill-in: mean bones %.3f mm, %d rounds %.3f mm, %d rounds %.3f mm\n", bone, e1[mean],
                kJointRounds, e1[dense], 2 * kJointRounds, e2[dense]);
    EXPECT_LT(e1[dense], e1[mean]) << bone;
    EXPECT_LT(std::abs(e2[dense] - e1[dense]), 0.1 * (e1[mean] - e1[dense])) << bone;
  }
  EXPECT_FALSE(evaluate_model(*model_, *corpus_, {}, 0).ok());
  EXPECT_FALSE(learning_curve(*model_, *corpus_, {8, 1000}, {}, kMaxEvalBoneRounds + 1).ok());
}

// The learning curve: a model and baselines from the first 8 training subjects, then the model
// itself (20), on the same held-out subjects; fewer training faces, worse fill-ins.
TEST_F(ModelTest, TheLearningCurveFallsWithMoreTrainingSubjects) {
  auto rows = learning_curve(*model_, *corpus_, {8, 1000});
  ASSERT_TRUE(rows.ok()) << rows.error();
  std::map<int, std::map<std::string, double>> e;
  for (const auto& r : *rows) e[r.train_size][r.method + "/" + r.task] = r.rms_mm_mean;
  ASSERT_EQ(e.size(), 2u);
  ASSERT_TRUE(e.count(8) && e.count(int(model_->training_ids.size())));
  EXPECT_EQ(e[8].size(), e[int(model_->training_ids.size())].size());
  // The ALM over the mean bones is held by them (4.67 and 4.68 mm: EvalReproducesHeldOutFaces...);
  // with the bones inferred it learns from more faces.
  for (const char* key :
       {"global_pca/dense", "global_pca/landmarks", "alm_no_anatomy/dense", "alm_inferred_bones/dense"}) {
    std::printf("%-22s 8 subjects %.3f mm, %zu subjects %.3f mm\n", key, e[8][key], model_->training_ids.size(),
                e[int(model_->training_ids.size())][key]);
    EXPECT_GT(e[8][key], e[int(model_->training_ids.size())][key]) << key;
  }
  EXPECT_FALSE(learning_curve(*model_, *corpus_, {8, 8}).ok());
}

// Edit plausibility: the editor's drags from held-out faces by each method, how far each moves the
// face off the space of real faces and how much of the drag it makes.
TEST_F(ModelTest, EditsFromHeldOutFacesAreMeasuredForPlausibilityAndReach) {
  auto rows = edit_plausibility(*model_, *corpus_);
  ASSERT_TRUE(rows.ok()) << rows.error();
  ASSERT_EQ(rows->size(), 5u * 3);  // 5 edits x alm, global_pca, laplacian
  std::map<std::string, double> off, reach;
  for (const auto& r : *rows) {
    EXPECT_EQ(r.subjects, kHoldout);
    EXPECT_GE(r.reach, 0);
    std::printf("%-10s %-11s off the face space %.3f mm (max %.3f), reach %.2f\n", r.method.c_str(), r.task.c_str(),
                r.rms_mm_mean, r.rms_mm_max, r.reach);
    off[r.method] += r.rms_mm_mean / 5;
    reach[r.method] += r.reach / 5;
  }
  EXPECT_GT(reach["laplacian"], 0.9);  // free-form editing puts the handle where it is dragged
  EXPECT_GT(reach["alm"], 0.5);
  EXPECT_LT(off["global_pca"], 1e-6);             // the PCA's span lies in the space of faces by construction
  EXPECT_LT(off["alm"], 0.5 * off["laplacian"]);  // the aim; measured 0.014 against 0.27 mm
}

}  // namespace
}  // namespace facesculpt
