// The sculpting core (issue 6) on a model of the fixture corpus with the CPU reference solver:
// every property asserted with numbers.
#include <gtest/gtest.h>

#include <algorithm>

#include "editor/editor.h"
#include "model/corpus_reader.h"
#include "model/model_builder.h"
#include "solver/alm_problem.h"
#include "solver/gauss_newton.h"

namespace facesculpt {
namespace {

class EditorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto c = read_corpus(TEST_CORPUS_DIR);
    ASSERT_TRUE(c.ok()) << c.error();
    auto m = build_model(*c, BuildOptions());
    ASSERT_TRUE(m.ok()) << m.error();
    model_ = new Model(std::move(*m));
  }
  static void TearDownTestSuite() { delete model_; }
  void SetUp() override {
    editor_ = std::make_unique<Editor>(*model_, 7);
    editor_->set_solver(&solver_);
  }
  int landmark(const std::string& name) const { return model_->landmarks.at(name); }
  static double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : v[v.size() / 2];
  }
  // Per vertex |a - b| for the vertices farther than r from c (on the face a).
  static std::vector<double> moved_beyond(const std::vector<Vec3>& a, const std::vector<Vec3>& b, const Vec3& c,
                                          double r) {
    std::vector<double> d;
    for (size_t v = 0; v < a.size(); ++v)
      if ((a[v] - c).norm() > r) d.push_back((a[v] - b[v]).norm());
    return d;
  }

  static Model* model_;
  GaussNewtonSolver solver_;
  std::unique_ptr<Editor> editor_;
};
Model* EditorTest::model_ = nullptr;

TEST_F(EditorTest, DragReachesItsTargetAndStaysInsideItsRegion) {
  const int v = landmark("nose_tip");
  const auto before = editor_->face();
  const Vec3 target = before[v] + Vec3(0, 0, 10);
  auto r = editor_->drag(v, target, 15, 40);
  ASSERT_TRUE(r.ok()) << r.error();
  const auto after = editor_->face();
  EXPECT_LT((after[v] - target).norm(), 1.0);
  EXPECT_LT(median(moved_beyond(before, after, before[v], 40)), 0.3);
  // No spike: the vertices within 5 mm follow the handle by at least half its move.
  for (size_t u = 0; u < after.size(); ++u)
    if ((before[u] - before[v]).norm() < 5) EXPECT_GT((after[u] - before[u]).z(), 5.0) << "vertex " << u;
  // No triangle flips: every triangle's normal keeps its side.
  int flipped = 0;
  for (const Triangle& t : triangulate(model_->faces)) {
    const Vec3 n0 = (before[t.b] - before[t.a]).cross(before[t.c] - before[t.a]);
    const Vec3 n1 = (after[t.b] - after[t.a]).cross(after[t.c] - after[t.a]);
    flipped += n0.dot(n1) <= 0;
  }
  EXPECT_EQ(flipped, 0);
}

TEST_F(EditorTest, ADragGestureIsOneUndoStepAndEndsOnItsTarget) {
  const int v = landmark("nose_tip");
  const auto before = editor_->face();
  ASSERT_TRUE(editor_->drag(v, before[v] + Vec3(0, 0, 2), 15, 40).ok());
  for (int i = 2; i <= 8; i += 2) ASSERT_TRUE(editor_->drag_move(v, before[v] + Vec3(0, 0.5 * i, i), 2).ok());
  const Vec3 target = before[v] + Vec3(0, 4, 8);
  ASSERT_TRUE(editor_->drag_move(v, target, 30).ok());
  EXPECT_LT((editor_->face()[v] - target).norm(), 1.0);
  EXPECT_EQ(editor_->undo_depth(), 1u);
  ASSERT_TRUE(editor_->undo().ok());
  EXPECT_EQ(editor_->face(), before);
  EXPECT_FALSE(editor_->drag_move(v, target, 2).ok());  // the gesture ended with the undo
}

TEST_F(EditorTest, ASliderGestureIsOneUndoStepAndEndsNearASingleEdit) {
  const auto before = editor_->face();
  ASSERT_TRUE(editor_->semantic("age", 5, std::nullopt).ok());
  for (double v : {10.0, 15.0}) ASSERT_TRUE(editor_->semantic_move("age", v, 2).ok());
  ASSERT_TRUE(editor_->semantic_move("age", 20, 30).ok());
  EXPECT_EQ(editor_->undo_depth(), 1u);
  const auto gesture = editor_->face();
  Editor single(*model_, 7);
  single.set_solver(&solver_);
  ASSERT_TRUE(single.semantic("age", 20, std::nullopt).ok());
  double worst = 0, ss = 0;
  for (size_t v = 0; v < gesture.size(); ++v) {
    worst = std::max(worst, (gesture[v] - single.face()[v]).norm());
    ss += (gesture[v] - single.face()[v]).squaredNorm();
  }
  // The same edit reached by another path (warm starts through 5, 10, 15 years): 0.017 mm RMS
  // here, 0.7 mm at the worst vertex (flat directions of the energy).
  EXPECT_LT(std::sqrt(ss / gesture.size()), 0.1) << "worst " << worst;
  EXPECT_FALSE(editor_->semantic_move("bmi", 3, 2).ok());
  ASSERT_TRUE(editor_->bone_pc(1, 0, 0.5).ok());
  ASSERT_TRUE(editor_->bone_pc_move(1, 0, 1.0, 30).ok());
  EXPECT_EQ(editor_->undo_depth(), 2u);  // the switch to anatomical mode is part of the bone edit's step
}

TEST_F(EditorTest, DragInTwoDimensionsLandsOnItsPixel) {
  View view;
  view.eye = Vec3(150, 40, 650);
  view.target = model_->mean_face[landmark("nose_tip")];
  const int v = landmark("mouth_corner_l");
  const Eigen::Vector2d px = project_to_pixels(view, editor_->face()[v]) + Eigen::Vector2d(6, -4);
  auto r = editor_->drag2d(v, view, px, 10, 30);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_LT((project_to_pixels(view, editor_->face()[v]) - px).norm(), 1.0);
}

TEST_F(EditorTest, AgeGloballyAgesTheFaceAndMovesTheBones) {
  const SemanticDirection* age = nullptr;
  for (const auto& s : model_->semantics)
    if (s.name == "age") age = &s;
  ASSERT_NE(age, nullptr);
  const auto before = editor_->face();
  const BoneState bones0 = editor_->bones();
  ASSERT_TRUE(editor_->semantic("age", 20, std::nullopt).ok());
  const auto after = editor_->face();
  // The model's age prediction of a face: its change along the age direction, in years.
  double num = 0, den = 0;
  for (size_t v = 0; v < after.size(); ++v) {
    num += (after[v] - before[v]).dot(age->face[v]);
    den += age->face[v].squaredNorm();
  }
  const double years = num / den;
  EXPECT_GT(years, 12);
  EXPECT_LT(years, 28);
  double bone_moved = 0;
  for (size_t v = 0; v < bones0.skull.size(); ++v)
    bone_moved = std::max(bone_moved, (editor_->bones().skull[v] - bones0.skull[v]).norm());
  EXPECT_GT(bone_moved, 0.1);
}

TEST_F(EditorTest, LocalSemanticEditStaysInItsRegion) {
  const auto before = editor_->face();
  Region region{before[landmark("pogonion")], 15, 35};
  ASSERT_TRUE(editor_->semantic("bmi", 8, region).ok());
  const auto after = editor_->face();
  const auto outside = moved_beyond(before, after, region.center, region.outer);
  EXPECT_LT(median(outside), 0.3);
  double inside = 0;
  for (size_t v = 0; v < after.size(); ++v)
    if ((before[v] - region.center).norm() < region.inner) inside = std::max(inside, (after[v] - before[v]).norm());
  EXPECT_GT(inside, 0.3);
}

TEST_F(EditorTest, MovingTheJawForwardMovesTheChinNotTheBrow) {
  const auto before = editor_->face();
  ASSERT_TRUE(editor_->move_jaw(Vec3(0, 0, 5), Vec3::Zero()).ok());
  const auto after = editor_->face();
  const double chin = after[landmark("pogonion")].z() - before[landmark("pogonion")].z();
  EXPECT_GT(chin, 2);
  EXPECT_LT(chin, 6);
  EXPECT_LT((after[landmark("glabella")] - before[landmark("glabella")]).norm(), 0.5);
}

TEST_F(EditorTest, ABonePcaSliderChangesTheSkinOverThatBone) {
  const auto before = editor_->face();
  ASSERT_TRUE(editor_->bone_pc(0, 0, 2.0).ok());
  const auto after = editor_->face();
  double most = 0;
  for (size_t v = 0; v < after.size(); ++v) most = std::max(most, (after[v] - before[v]).norm());
  EXPECT_GT(most, 0.5);
}

TEST_F(EditorTest, BakeKeepsTheFaceAndLeavesNoEnergy) {
  const int v = landmark("nose_tip");
  ASSERT_TRUE(editor_->drag(v, editor_->face()[v] + Vec3(0, 3, 6), 15, 40).ok());
  const auto before = editor_->face();
  ASSERT_TRUE(editor_->bake().ok());
  const auto after = editor_->face();
  double worst = 0;
  for (size_t i = 0; i < after.size(); ++i) worst = std::max(worst, (after[i] - before[i]).norm());
  EXPECT_LT(worst, 1e-4);
  ConstraintSet none;
  none.weights = mode_weights(EditMode::kDirect);
  const double e = AlmProblem(editor_->model(), editor_->bones(), none).energy(editor_->params());
  EXPECT_LT(e, 1e-6);
  // And editing goes on from there.
  const Vec3 target = after[v] + Vec3(0, 0, 4);
  ASSERT_TRUE(editor_->drag(v, target, 15, 40).ok());
  EXPECT_LT((editor_->face()[v] - target).norm(), 1.0);
}

TEST_F(EditorTest, UndoAndRedoReproduceGeometryExactly) {
  const auto f0 = editor_->face();
  ASSERT_TRUE(editor_->semantic("gender", 0.5, std::nullopt).ok());
  const auto f1 = editor_->face();
  ASSERT_TRUE(editor_->move_jaw(Vec3(0, -2, 3), Vec3(4, 0, 0)).ok());  // bakes: a mode switch
  const auto f2 = editor_->face();
  const BoneState b2 = editor_->bones();
  ASSERT_TRUE(editor_->undo().ok());
  EXPECT_EQ(editor_->face(), f1);
  ASSERT_TRUE(editor_->undo().ok());
  EXPECT_EQ(editor_->face(), f0);
  EXPECT_FALSE(editor_->undo().ok());
  ASSERT_TRUE(editor_->redo().ok());
  ASSERT_TRUE(editor_->redo().ok());
  EXPECT_EQ(editor_->face(), f2);
  EXPECT_EQ(editor_->bones().jaw, b2.jaw);
  EXPECT_FALSE(editor_->redo().ok());
}

TEST_F(EditorTest, SymmetricDragMovesTheMirroredSideByTheMirroredAmount) {
  ASSERT_TRUE(editor_->set_symmetry(true).ok());
  const int l = landmark("mouth_corner_l"), r = landmark("mouth_corner_r");
  const auto before = editor_->face();
  const Vec3 d(3, 1, 2);
  ASSERT_TRUE(editor_->drag(l, before[l] + d, 10, 30).ok());
  const auto after = editor_->face();
  const Vec3 dl = after[l] - before[l], dr = after[r] - before[r];
  EXPECT_LT((dr - Vec3(-dl.x(), dl.y(), dl.z())).norm(), 0.5) << "left " << dl.transpose() << " right " << dr.transpose();
  EXPECT_GT(dl.norm(), 1.0);
}

TEST_F(EditorTest, RandomFacesAreReproducibleAndWithinTheCorpus) {
  const auto mean = editor_->face();
  ASSERT_TRUE(editor_->random_face(11, 1.0).ok());
  const auto a = editor_->face();
  Editor other(*model_, 7);
  other.set_solver(&solver_);
  ASSERT_TRUE(other.random_face(11, 1.0).ok());
  EXPECT_EQ(other.face(), a);
  ASSERT_TRUE(other.random_face(12, 1.0).ok());
  double most = 0, apart = 0;
  for (size_t v = 0; v < a.size(); ++v) {
    most = std::max(most, (a[v] - mean[v]).norm());
    apart = std::max(apart, (other.face()[v] - a[v]).norm());
  }
  EXPECT_GT(most, 1.0);   // a different face
  EXPECT_LT(most, 40.0);  // of human proportions
  EXPECT_GT(apart, 1.0);  // another seed, another face
}

TEST_F(EditorTest, BadEditsAreRefusedAndChangeNothing) {
  const auto f0 = editor_->face();
  EXPECT_FALSE(editor_->drag(-1, Vec3::Zero(), 10, 20).ok());
  EXPECT_FALSE(editor_->drag(0, Vec3(std::nan(""), 0, 0), 10, 20).ok());
  EXPECT_FALSE(editor_->drag(0, Vec3::Zero(), 20, 10).ok());
  EXPECT_FALSE(editor_->semantic("wisdom", 1, std::nullopt).ok());
  EXPECT_FALSE(editor_->bone_pc(0, 999, 1).ok());
  EXPECT_FALSE(editor_->bone_pc(2, 0, 1).ok());
  EXPECT_EQ(editor_->face(), f0);
  EXPECT_EQ(editor_->undo_depth(), 0u);
}

}  // namespace
}  // namespace facesculpt
