// Bones inferred from the skin: a skin solved over bones of known coefficients gives them back,
// and a held-out subject's own skin gives bones closer to its own than the mean bones are. (The
// ALM's fill-in of a held-out face with them is measured by ModelTest's eval test.)
#include "solver/bone_fit.h"

#include <gtest/gtest.h>

#include "editor/edit_mode.h"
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
  Eigen::VectorXd skull = Eigen::VectorXd::Zero(m.skull.variance.size()), jaw = Eigen::VectorXd::Zero(m.jaw.variance.size());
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

}  // namespace
}  // namespace facesculpt
