// Seeded random sequences of ordinary edits and what they leave (docs/quality.md#sequences), on
// the model suite's model; and the generalized winding number that says what is under the skin.
#include "eval/edit_sequences.h"

#include <gtest/gtest.h>

#include "editor/editor.h"
#include "eval/under_skin.h"
#include "eval/winding_number.h"
#include "model_fixture.h"
#include "rigid_align.h"
#include "solver/gauss_newton.h"
#include "solver/solver.h"

namespace facesculpt {
namespace {

// The clustered sum is the exact one to within a few hundredths at the bones' vertices (which
// lie from a millimetre under the skin to deep inside), near 1 deep inside and near 0 far away.
TEST_F(ModelTest, TheFastWindingNumberIsTheExactOneAtTheBones) {
  const std::vector<Triangle> T = triangulate(model_->faces);
  const WindingNumber w(model_->mean_face, T);
  const BoneState rest = rest_bones(*model_);
  double most = 0;
  int inside = 0, checked = 0;
  for (const std::vector<Vec3>* bone : {&rest.skull, &rest.jaw})
    for (size_t v = 0; v < bone->size(); v += 7, ++checked) {
      const double exact = w.exact((*bone)[v]);
      most = std::max(most, std::abs(w.fast((*bone)[v]) - exact));
      inside += exact > 0.5;
    }
  Vec3 lo, hi;
  bounds(model_->mean_face, &lo, &hi);
  std::printf("winding number: %zu clusters; fast within %.4f of exact at %d bone vertices, %d inside\n", w.clusters(),
              most, checked, inside);
  EXPECT_LT(most, 0.05);
  EXPECT_GT(inside, checked / 2);
  EXPECT_NEAR(w.exact(0.5 * (lo + hi)), 1.0, 0.2);
  EXPECT_NEAR(w.exact(hi + 10 * (hi - lo)), 0.0, 0.01);
}

// A skull mode set to 2 standard deviations either way from the mean face carries the skin
// with it (the model's bone points are the bone's: no B alpha, docs/design.md#energy): at every
// anatomical sample the skin moves along the bone-to-skin direction as its bone point does, and
// the bone stays under the skin. A build with the bone-point subspace (B alpha on top of the
// bone the mode has set) lets the skin lag its bone here by as much as the bone moves (4.9-6.4
// mm RMS at pc 0, against 1.0-1.3) and takes 1.9% of the bones through; its figures are printed
// beside, and it must differ (so the measure can tell).
TEST_F(ModelTest, ASkullModeCarriesTheSkinWithIt) {
  const Model& subspace = bone_point_subspace_model();
  ASSERT_FALSE(subspace.samples.empty());
  double worst_subspace = 1;  // the least share under the skin with the subspace
  for (const Model* model : {static_cast<const Model*>(model_), &subspace}) {
    const Model& m = *model;
    const bool checked = model == model_;
    double offsets = 0;
    for (const AnatomicalSample& a : m.samples) offsets += a.d_point.squaredNorm();
    ASSERT_EQ(offsets == 0, checked);
    const std::vector<Triangle> T = triangulate(m.faces);
    WindingNumber w(m.mean_face, T);
    const BoneState rest = rest_bones(m);
    const UnderSkin under = under_skin(w, rest);
    std::vector<Vec3> b0, n0;
    samples_on_bones(m, rest, &b0, &n0);
    GaussNewtonSolver cpu;
    for (int pc = 0; pc < std::min<int>(3, int(m.skull.variance.size())); ++pc)
      for (double value : {-2.0, 2.0}) {
        Editor editor(m, 1);
        editor.set_solver(&cpu);
        ASSERT_TRUE(editor.apply(ops::Bone{0, pc, value}).ok());
        const std::vector<Vec3> X = editor.face();
        const BoneState& B = editor.bones();
        std::vector<Vec3> b, n;
        samples_on_bones(m, B, &b, &n);
        double bone_moved = 0, lag = 0;  // sums of squares over the samples
        for (size_t j = 0; j < m.samples.size(); ++j) {
          const int v = m.samples[j].vertex;
          const double db = (b[j] - b0[j]).dot(n0[j]), dx = (X[v] - m.mean_face[v]).dot(n0[j]);
          bone_moved += db * db;
          lag += (dx - db) * (dx - db);
        }
        w.set_face(X);
        const double still = share_under_skin(w, under, B);
        const double rms_bone = std::sqrt(bone_moved / m.samples.size()), rms_lag = std::sqrt(lag / m.samples.size());
        std::printf(
            "%s: skull pc %d at %+.0f SD: bone points moved %.2f mm RMS along the normal, the skin %.2f mm RMS apart "
            "from them; %.2f%% of the bones still under the skin\n",
            checked ? "the model" : "bone-point subspace", pc, value, rms_bone, rms_lag, 100.0 * still);
        if (!checked) {
          worst_subspace = std::min(worst_subspace, still);
          continue;
        }
        EXPECT_LT(rms_lag, 0.5 * rms_bone) << "pc " << pc << " at " << value;
        EXPECT_GE(still, 0.995) << "pc " << pc << " at " << value;
      }
  }
  EXPECT_LT(worst_subspace, 0.995);
}

// Sequences replay exactly from their seed, every op applies, and the figures say where folds
// are. These 4 on this model (24 subjects, 40 patches, symmetric, the mouth corners' wider band)
// turn no triangle over and fold none back (before that band one turned 7 after a jaw move, at
// a lid's and a mouth corner: docs/design.md#folds); the bones stay under the skin (99.97% at
// the least, held to their thickness over the bones; 98.4% with the bone-point subspace).
TEST_F(ModelTest, EditSequencesReplayFromTheirSeedAndSayWhereFoldsAre) {
  EditSequenceOptions o;
  o.sequences = 4;
  o.ops = 10;
  o.seed = 5;
  auto a = edit_sequences(*model_, o);
  ASSERT_TRUE(a.ok()) << a.error();
  auto b = edit_sequences(*model_, o);
  ASSERT_TRUE(b.ok()) << b.error();
  ASSERT_EQ(a->size(), 4u);
  for (size_t i = 0; i < a->size(); ++i) {
    const EditSequenceFigure &f = (*a)[i], &g = (*b)[i];
    std::printf(
        "seed %llu: %d ops, most turned %d (%s), worst cos %.3f, folded back %d (%s), under the skin %.2f%% (%s)\n",
        (unsigned long long)f.seed, f.ops, f.most_turned, f.turned_at.c_str(), f.worst_cos, f.most_folded,
        f.folded_at.c_str(), 100 * f.under_skin, f.under_skin_at.c_str());
    EXPECT_EQ(f.seed, o.seed + i);
    EXPECT_TRUE(f.error.empty()) << f.error;
    EXPECT_EQ(f.ops, o.ops);
    EXPECT_EQ(f.most_turned, g.most_turned);
    EXPECT_EQ(f.turned_at, g.turned_at);
    EXPECT_EQ(f.under_skin, g.under_skin);
    EXPECT_EQ(f.most_folded, g.most_folded);
    EXPECT_EQ(f.folded_at.empty(), f.most_folded == 0);
    EXPECT_GE(f.worst_cos, -1.0);
    EXPECT_LE(f.worst_cos, 1.0);
    EXPECT_EQ(f.most_turned > 0, f.worst_cos <= 0);
    EXPECT_GE(f.under_skin, 0.99);  // the aim for ordinary edits
  }
  EXPECT_EQ(edit_sequences(*model_, EditSequenceOptions{0, 1, 1}).ok(), false);
}

// The ordinary bounds hold on the face's state, not on each op: however the ops and the
// bakes between them fall, the jaw stays opened within 10 degrees of its rest pose. Drawn per
// op, three openings with a drag between them opened it by their sum. (Its place is not
// checked: the global sliders move the bones too, by the corpus' bone differentials.)
TEST_F(ModelTest, OrdinaryEditsKeepTheJawWithinItsOrdinaryPose) {
  const BoneState rest = rest_bones(*model_);
  GaussNewtonSolver cpu;
  double most_open = 0;
  int jaw_ops = 0;
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    Editor editor(*model_, seed);
    editor.set_solver(&cpu);
    OrdinaryEdits edits(*model_, seed);
    for (int k = 0; k < 16; ++k) {
      std::string kind;
      const EditOp op = edits.next(editor, &kind);
      ASSERT_TRUE(editor.apply(op).ok()) << seed << " " << k << " " << kind;
      if (kind != "jaw") continue;
      ++jaw_ops;
      Eigen::Matrix3d R;
      Vec3 t;
      rigid_align(rest.jaw, editor.bones().jaw, &R, &t);  // jaw ~ R rest + t
      most_open = std::max(most_open, Eigen::AngleAxisd(R).angle() * 180 / M_PI);
    }
  }
  std::printf("%d jaw ops: the jaw opened at most %.2f degrees from rest\n", jaw_ops, most_open);
  EXPECT_GT(jaw_ops, 6);
  EXPECT_LE(most_open, 10.5);  // the bone modes and sliders the sequences set turn it a little too
}

}  // namespace
}  // namespace facesculpt
