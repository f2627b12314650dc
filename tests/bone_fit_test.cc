// Bones inferred from the skin: a skin solved over bones of known coefficients gives them back,
// and a held-out subject's own skin gives bones closer to its own than the mean bones are. (The
// ALM's fill-in of a held-out face with them is measured by ModelTest's eval test.)
#include "solver/bone_fit.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "editor/edit_mode.h"
#include "model/bone_frame.h"
#include "model_fixture.h"
#include "solver/gauss_newton.h"
#include "test_data.h"

namespace facesculpt {
namespace {

// The fixture model (model_fixture.h), and a skin solved on it.
class BoneFitTest : public ModelTest {
 protected:
  // The ALM's skin over `bones` pulled to `targets` at `vertices` (direct mode's weights).
  static std::vector<PatchParams> skin(const BoneState& bones, const std::vector<int>& vertices,
                                       const std::vector<Vec3>& targets, EditMode mode = EditMode::kDirect) {
    ConstraintSet c;
    for (size_t i = 0; i < vertices.size(); ++i) c.positions.push_back({vertices[i], targets[i], 1.0});
    c.weights = mode_weights(mode);
    auto params = rest_params(*model_);
    GaussNewtonSolver solver;
    auto r = solver.solve(*model_, bones, c, &params, {});
    EXPECT_TRUE(r.ok()) << r.error();
    return params;
  }
};

TEST_F(BoneFitTest, ASkinOverKnownBonesGivesTheirCoefficientsBack) {
  const Model& m = *model_;
  Eigen::VectorXd skull = Eigen::VectorXd::Zero(m.skull.variance.size()),
                  jaw = Eigen::VectorXd::Zero(m.jaw.variance.size());
  skull[0] = 1.5;
  jaw[0] = -1.0;
  const BonePose pose = rest_pose(m);
  const BoneState bones = posed_bones(m, pose, skull, jaw);
  // The skin that E_A alone asks of these bones (anatomical mode, no targets but the nose tip
  // held where the mean face has it, so the solve has a constraint).
  const int nose = m.landmarks.at("nose_tip");
  const auto params = skin(bones, {nose}, {m.mean_face[nose]}, EditMode::kAnatomical);
  const Eigen::VectorXd zs = Eigen::VectorXd::Zero(skull.size()), zj = Eigen::VectorXd::Zero(jaw.size());
  auto fit = fit_bones(m, params, pose, zs, zj, {});
  ASSERT_TRUE(fit.ok()) << fit.error();
  std::printf("recovered skull pc0 %.3f (1.5), jaw pc0 %.3f (-1.0); energy %.1f -> %.1f in %d iterations\n",
              fit->skull_pc[0], fit->jaw_pc[0], fit->energy_before, fit->energy_after, fit->iterations);
  EXPECT_LT(fit->energy_after, fit->energy_before);
  EXPECT_NEAR(fit->skull_pc[0], 1.5, 0.3);
  EXPECT_NEAR(fit->jaw_pc[0], -1.0, 0.3);
  const BoneState back = posed_bones(m, pose, fit->skull_pc, fit->jaw_pc);
  EXPECT_LT(rms(back.skull, bones.skull), 0.3 * rms(m.skull.mean, bones.skull));
  EXPECT_LT(rms(back.jaw, bones.jaw), 0.3 * rms(m.jaw.mean, bones.jaw));
}

// From a held-out subject's own skin (its faces' patch fits: what a scan gives), bones closer to
// its own skull and jaw than the mean bones. The bone PCA could come within 1.5 mm of them
// (their projection); the skin tells a part of that.
TEST_F(BoneFitTest, AHeldOutSkinGivesBonesCloserToItsOwnThanTheMean) {
  const Model& m = *model_;
  double mean_skull = 0, mean_jaw = 0, fit_skull = 0, fit_jaw = 0;
  for (int h = 0; h < kHoldout; ++h) {
    const CorpusSubject& s = corpus_->subjects[corpus_->subjects.size() - kHoldout + h];
    auto fit = fit_bones(m, params_of_face(m, s.face), rest_pose(m), Eigen::VectorXd::Zero(m.skull.variance.size()),
                         Eigen::VectorXd::Zero(m.jaw.variance.size()), {});
    ASSERT_TRUE(fit.ok()) << fit.error();
    EXPECT_LT(fit->energy_after, fit->energy_before);
    const BoneState b = posed_bones(m, rest_pose(m), fit->skull_pc, fit->jaw_pc);
    std::printf("%s: skull %.2f -> %.2f mm RMS, jaw %.2f -> %.2f mm RMS from its own\n", s.id.c_str(),
                rms(m.skull.mean, s.skull), rms(b.skull, s.skull), rms(m.jaw.mean, s.jaw), rms(b.jaw, s.jaw));
    mean_skull += rms(m.skull.mean, s.skull) / kHoldout;
    mean_jaw += rms(m.jaw.mean, s.jaw) / kHoldout;
    fit_skull += rms(b.skull, s.skull) / kHoldout;
    fit_jaw += rms(b.jaw, s.jaw) / kHoldout;
  }
  std::printf("held-out bones from their skin: skull %.2f -> %.2f mm, jaw %.2f -> %.2f mm\n", mean_skull, fit_skull,
              mean_jaw, fit_jaw);
  EXPECT_LT(fit_skull, 0.8 * mean_skull);
  EXPECT_LT(fit_jaw, 0.85 * mean_jaw);
}

// The skin's parameters of a face reproduce it as the patches can: the training faces' own
// projections (TrainingFacesAreReconstructedFromTheirPatchProjections bounds them by 1.2 mm).
TEST_F(BoneFitTest, TheParamsOfAFaceBlendBackToIt) {
  const CorpusSubject& s = corpus_->subjects[0];
  EXPECT_LT(rms(blend(*model_, params_of_face(*model_, s.face)), s.face), 1.2);
}

// The bones as unknowns are linearized about the bones given: each sample's bone point and
// direction at c0 + dc are those of the posed bones to second order in dc (a tenth of a
// standard deviation here).
TEST_F(BoneFitTest, TheBonesUnknownsFollowThePosedBonesToFirstOrder) {
  const Model& m = *model_;
  const BonePose pose = rest_pose(m);
  Eigen::VectorXd skull = Eigen::VectorXd::Zero(m.skull.variance.size()),
                  jaw = Eigen::VectorXd::Zero(m.jaw.variance.size());
  skull[1] = 0.8;
  jaw[0] = -0.6;
  const BoneUnknowns u = bone_unknowns(m, pose, skull, jaw, {});
  ASSERT_EQ(u.count(), skull.size() + jaw.size());
  EXPECT_DOUBLE_EQ(u.prior, 500 * 2.0 * 2.0);  // w_A prior_mm^2
  for (const double step : {0.1, 0.05}) {
    Eigen::VectorXd dc(u.count());
    for (Eigen::Index k = 0; k < dc.size(); ++k) dc[k] = step * ((k % 3) - 1.0);
    const BoneState from = posed_bones(m, pose, skull, jaw);
    const BoneState to = posed_bones(m, pose, skull + dc.head(skull.size()), jaw + dc.tail(jaw.size()));
    double moved = 0, point_off = 0, normal_off = 0, turned = 0;
    for (size_t j = 0; j < m.samples.size(); ++j) {
      const AnatomicalSample& a = m.samples[j];
      const BoneModel& bone = a.bone == 0 ? m.skull : m.jaw;
      Vec3 p0, n0, p1, n1;
      sample_on_bone(a, bone, a.bone == 0 ? from.skull : from.jaw, &p0, &n0);
      sample_on_bone(a, bone, a.bone == 0 ? to.skull : to.jaw, &p1, &n1);
      moved = std::max(moved, (p1 - p0).norm());
      turned = std::max(turned, (n1 - n0).norm());
      point_off = std::max(point_off, (p1 - p0 - u.point.middleRows(3 * j, 3) * dc).norm());
      normal_off = std::max(normal_off, (n1 - n0 - u.normal.middleRows(3 * j, 3) * dc).norm());
    }
    std::printf("dc %.2f: points moved up to %.3f mm (linear model off by %.2e), directions turned %.4f (off %.2e)\n",
                step, moved, point_off, turned, normal_off);
    EXPECT_GT(moved, 0.1);
    EXPECT_LT(point_off, 1e-2 * moved);
    EXPECT_LT(normal_off, 0.05 * turned);
  }
}

// Each sample's bone-to-skin direction is continuous in the bones' coefficients, also for the
// samples whose direction lies nearly in their triangle's plane (an edge seen from the skin),
// where a frame oriented by the direction itself flips (by about 2) as soon as the triangle
// turns past it: for the 5 samples of the model nearest to that, the bones walked along the
// coefficients' direction that turns the triangle's normal across the bone-to-skin direction
// fastest, to twice where it crosses (within 4 standard deviations), in steps of 1/200.
TEST_F(BoneFitTest, TheSamplesDirectionsTurnContinuouslyWithTheBones) {
  const Model& m = *model_;
  const BonePose pose = rest_pose(m);
  const Eigen::Index ks = m.skull.variance.size(), kj = m.jaw.variance.size();
  auto posed = [&](const Eigen::VectorXd& c) { return posed_bones(m, pose, c.head(ks), c.tail(kj)); };
  // The cosine between sample j's triangle normal (unoriented) and its bone-to-skin direction.
  auto cosine = [&](size_t j, const BoneState& b) {
    const AnatomicalSample& a = m.samples[j];
    const std::vector<Vec3>& V = a.bone == 0 ? b.skull : b.jaw;
    const Triangle& t = (a.bone == 0 ? m.skull : m.jaw).triangles[a.triangle];
    return (V[t.b] - V[t.a]).cross(V[t.c] - V[t.a]).normalized().dot(a.normal);
  };
  const BoneState mean = posed(Eigen::VectorXd::Zero(ks + kj));
  std::vector<size_t> order(m.samples.size());
  for (size_t j = 0; j < order.size(); ++j) order[j] = j;
  std::sort(order.begin(), order.end(),
            [&](size_t x, size_t y) { return std::abs(cosine(x, mean)) < std::abs(cosine(y, mean)); });
  int crossed = 0;
  double worst = 0;
  for (size_t q = 0; q < 5; ++q) {
    const size_t j = order[q];
    Eigen::VectorXd grad(ks + kj);
    for (Eigen::Index k = 0; k < grad.size(); ++k) {
      Eigen::VectorXd e = Eigen::VectorXd::Zero(ks + kj);
      e[k] = 1e-3;
      grad[k] = (cosine(j, posed(e)) - cosine(j, posed(-e))) / 2e-3;
    }
    const double c0 = cosine(j, mean), reach = std::min(4.0, 2 * std::abs(c0) / grad.norm());
    const Eigen::VectorXd to = (c0 > 0 ? -reach : reach) * grad.normalized();
    Vec3 before, p, now;
    const AnatomicalSample& a = m.samples[j];
    const BoneModel& bone = a.bone == 0 ? m.skull : m.jaw;
    sample_on_bone(a, bone, a.bone == 0 ? mean.skull : mean.jaw, &p, &before);
    for (int i = 1; i <= 200; ++i) {
      const BoneState b = posed(to * (i / 200.0));
      sample_on_bone(a, bone, a.bone == 0 ? b.skull : b.jaw, &p, &now);
      worst = std::max(worst, (now - before).norm());
      before = now;
    }
    const double end = cosine(j, posed(to));
    std::printf("sample %zu: cosine %.3f at the mean, %.3f after %.2f standard deviations\n", j, c0, end, to.norm());
    crossed += (end > 0) != (c0 > 0);
  }
  std::printf("largest step of a direction: %.2e\n", worst);
  EXPECT_GE(crossed, 1);  // some triangle did turn across its sample's direction
  EXPECT_LT(worst, 0.05);
}

// The skin and the bones in one solve: from a held-out subject's whole skin as targets, the
// solve's bones are a minimum of the joint energy in c too (fitting the bones to its skin again
// moves them little), closer to the subject's own than the mean bones, and the joint energy
// ends below the fixed-bone solve's.
TEST_F(BoneFitTest, OneJointSolveReachesTheMinimumInTheBones) {
  const Model& m = *model_;
  const CorpusSubject& s = corpus_->subjects[corpus_->subjects.size() - 1];
  ConstraintSet c;
  for (size_t v = 0; v < s.face.size(); ++v) c.positions.push_back({int(v), s.face[v], 1.0});
  c.weights = mode_weights(EditMode::kDirect);
  c.weights.projection = 0;
  GaussNewtonSolver solver;
  auto fixed = rest_params(m);
  auto plain = solver.solve(m, rest_bones(m), c, &fixed, {});
  ASSERT_TRUE(plain.ok()) << plain.error();
  auto params = fixed;
  BoneFitOptions fo;
  fo.anatomy = c.weights.anatomy;
  Eigen::VectorXd skull = Eigen::VectorXd::Zero(m.skull.variance.size()),
                  jaw = Eigen::VectorXd::Zero(m.jaw.variance.size());
  std::vector<double> energies;
  auto st = solve_with_bones(m, rest_pose(m), c, fo, kJointRounds, &skull, &jaw,
                             [&](const BoneState& b, const ConstraintSet& joint) {
                               auto r = solver.solve(m, b, joint, &params, {});
                               if (r) energies.push_back(r->final_energy);
                               return r;
                             });
  ASSERT_TRUE(st.ok()) << st.error();
  ASSERT_EQ(energies.size(), size_t(kJointRounds));
  // Below the fixed bones' minimum: the prior costs less than the bones save.
  EXPECT_LT(energies.back(), plain->final_energy);
  auto again = fit_bones(m, params, rest_pose(m), skull, jaw, fo);
  ASSERT_TRUE(again.ok()) << again.error();
  Eigen::VectorXd c_joint(skull.size() + jaw.size()), c_fit(c_joint.size());
  c_joint << skull, jaw;
  c_fit << again->skull_pc, again->jaw_pc;
  const BoneState& b = *st;
  std::printf(
      "joint: E %.1f (bones fixed %.1f); |c| %.3f, a fit to its skin moves c by %.4f; skull %.2f -> %.2f mm, "
      "jaw %.2f -> %.2f mm from its own\n",
      energies.back(), plain->final_energy, c_joint.norm(), (c_fit - c_joint).norm(), rms(m.skull.mean, s.skull),
      rms(b.skull, s.skull), rms(m.jaw.mean, s.jaw), rms(b.jaw, s.jaw));
  EXPECT_GT(c_joint.norm(), 0.3);
  EXPECT_LT((c_fit - c_joint).norm(), 0.05 * c_joint.norm());
  EXPECT_LT(rms(b.skull, s.skull) + rms(b.jaw, s.jaw), rms(m.skull.mean, s.skull) + rms(m.jaw.mean, s.jaw));
}

// Only backends that solve the bones take them as unknowns; the others say so.
TEST_F(BoneFitTest, BackendsThatKeepTheBonesFixedRefuseThemAsUnknowns) {
  const Model& m = *model_;
  ConstraintSet c;
  c.positions.push_back({m.landmarks.at("nose_tip"), m.mean_face[m.landmarks.at("nose_tip")], 1.0});
  c.bones = bone_unknowns(m, rest_pose(m), Eigen::VectorXd::Zero(m.skull.variance.size()),
                          Eigen::VectorXd::Zero(m.jaw.variance.size()), {});
  const BoneState bones = rest_bones(m);
  EXPECT_TRUE(validate_constraints(m, bones, c).ok());
  const Status st = validate_fixed_bones("ceres", m, bones, c);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("ceres"), std::string::npos) << st.error();
  c.bones.prior = 0;
  EXPECT_FALSE(validate_constraints(m, bones, c).ok());
  c.bones.prior = 1;
  c.bones.point.conservativeResize(c.bones.point.rows() - 3, Eigen::NoChange);
  EXPECT_FALSE(validate_constraints(m, bones, c).ok());
}

}  // namespace
}  // namespace facesculpt
