// The sculpting core (docs/design.md#edit-ops) on a model of the fixture corpus with the CPU reference solver:
// every property asserted with numbers.
#include "editor/editor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

#include "editor/session.h"
#include "model/bone_frame.h"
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
  static void TearDownTestSuite() {
    delete model_;
    delete asymmetric_;
    asymmetric_ = nullptr;
  }
  // The fixture corpus' model built with --asymmetric, made on first use.
  static const Model& asymmetric() {
    if (!asymmetric_) {
      auto c = read_corpus(TEST_CORPUS_DIR);
      EXPECT_TRUE(c.ok()) << c.error();
      BuildOptions o;
      o.symmetric = false;
      auto m = build_model(*c, o);
      EXPECT_TRUE(m.ok()) << m.error();
      asymmetric_ = new Model(std::move(*m));
    }
    return *asymmetric_;
  }
  void SetUp() override {
    editor_ = std::make_unique<Editor>(*model_, 7);
    editor_->set_solver(&solver_);
  }
  int landmark(const std::string& name) const { return model_->landmarks.at(name); }
  // The ops, as a front end makes them.
  static ops::Drag drag_op(int v, const Vec3& to, double inner = 15, double outer = 40) {
    ops::Drag d;
    d.point.vertex = v;
    d.to = to;
    d.inner = inner;
    d.outer = outer;
    return d;
  }
  static ops::Semantic semantic_op(const std::string& feature, double value,
                                   std::optional<ops::SemanticRegion> r = {}) {
    return ops::Semantic{feature, value, r};
  }
  Result<OpReport> drag(int v, const Vec3& to, double inner = 15, double outer = 40, Gesture g = Gesture::kWhole) {
    return editor_->apply(drag_op(v, to, inner, outer), g);
  }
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
  static inline Model* asymmetric_ = nullptr;
  GaussNewtonSolver solver_;
  std::unique_ptr<Editor> editor_;
};
Model* EditorTest::model_ = nullptr;

// How the skin over one bone followed it between two states: over the samples of `bone` whose
// bone point moved more than `min_move` mm, how many skin vertices moved the same way, the skin's
// move along the bone's summed, the bone's move summed; and the skin's move over the other bone.
struct SkinOverBone {
  int moved = 0, same_way = 0, other_samples = 0;
  double along = 0, bone_move = 0, other_skin = 0;
};
SkinOverBone skin_over_bone(const Model& m, const std::vector<Vec3>& before, const std::vector<Vec3>& after,
                            const BoneState& bones0, const BoneState& bones1, int bone, double min_move) {
  SkinOverBone f;
  for (const AnatomicalSample& a : m.samples) {
    const Vec3 ds = after[a.vertex] - before[a.vertex];
    if (a.bone != bone) {
      f.other_skin += ds.norm(), ++f.other_samples;
      continue;
    }
    const BoneModel& bm = bone == 0 ? m.skull : m.jaw;
    Vec3 b0, b1, n;
    sample_on_bone(a, bm, bone == 0 ? bones0.skull : bones0.jaw, &b0, &n);
    sample_on_bone(a, bm, bone == 0 ? bones1.skull : bones1.jaw, &b1, &n);
    const Vec3 db = b1 - b0;
    if (db.norm() < min_move) continue;
    ++f.moved;
    f.same_way += ds.dot(db) > 0;
    f.along += ds.dot(db.normalized());
    f.bone_move += db.norm();
  }
  return f;
}

TEST_F(EditorTest, DragReachesItsTargetAndStaysInsideItsRegion) {
  const int v = landmark("nose_tip");
  const auto before = editor_->face();
  const Vec3 target = before[v] + Vec3(0, 0, 10);
  auto r = drag(v, target, 15, 40);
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
  ASSERT_TRUE(drag(v, before[v] + Vec3(0, 0, 2), 15, 40, Gesture::kBegin).ok());
  for (int i = 2; i <= 8; i += 2) ASSERT_TRUE(drag(v, before[v] + Vec3(0, 0.5 * i, i), 15, 40, Gesture::kMove).ok());
  EXPECT_TRUE(editor_->log().empty());  // a gesture is logged when it ends
  const Vec3 target = before[v] + Vec3(0, 4, 8);
  ASSERT_TRUE(drag(v, target, 15, 40, Gesture::kEnd).ok());
  EXPECT_LT((editor_->face()[v] - target).norm(), 1.0);
  EXPECT_EQ(editor_->undo_depth(), 1u);
  ASSERT_EQ(editor_->log().size(), 1u);  // one op: the final target
  EXPECT_EQ(*std::get<ops::Drag>(editor_->log()[0]).to, target);
  EXPECT_FALSE(drag(v, target, 15, 40, Gesture::kMove).ok());  // the gesture has ended
  ASSERT_TRUE(drag(v, before[v] + Vec3(0, 0, 2), 15, 40, Gesture::kBegin).ok());
  EXPECT_FALSE(drag(v + 1, target, 15, 40, Gesture::kMove).ok());   // another vertex: not this gesture
  EXPECT_FALSE(editor_->apply(ops::Bake{}, Gesture::kBegin).ok());  // not a gesture
  ASSERT_TRUE(editor_->apply(ops::Undo{}).ok());
  ASSERT_TRUE(editor_->apply(ops::Undo{}).ok());
  EXPECT_EQ(editor_->face(), before);
  EXPECT_FALSE(drag(v, target, 15, 40, Gesture::kMove).ok());  // the gesture ended with the undo
  // Undo during a gesture cancels it, nothing else may interrupt it, and the log still
  // replays to the face the user sees.
  ASSERT_TRUE(drag(v, before[v] + Vec3(0, 0, 3)).ok());
  ASSERT_TRUE(drag(v, before[v] + Vec3(0, 2, 6), 15, 40, Gesture::kBegin).ok());
  EXPECT_FALSE(editor_->apply(ops::Bake{}).ok());
  EXPECT_FALSE(editor_->apply(ops::Redo{}).ok());
  EXPECT_FALSE(editor_->apply(semantic_op("age", 3), Gesture::kBegin).ok());
  const auto one_drag = editor_->undo_depth();
  ASSERT_TRUE(editor_->apply(ops::Undo{}).ok());
  EXPECT_EQ(editor_->undo_depth(), one_drag - 1);
  Editor again(*model_, 7);
  again.set_solver(&solver_);
  ASSERT_TRUE(replay(&again, editor_->log()).ok());
  EXPECT_EQ(again.face(), editor_->face());
  EXPECT_EQ(again.undo_depth(), editor_->undo_depth());
}

TEST_F(EditorTest, ASliderGestureIsOneUndoStepAndEndsNearASingleEdit) {
  const auto before = editor_->face();
  ASSERT_TRUE(editor_->apply(semantic_op("age", 5), Gesture::kBegin).ok());
  for (double v : {10.0, 15.0}) ASSERT_TRUE(editor_->apply(semantic_op("age", v), Gesture::kMove).ok());
  ASSERT_TRUE(editor_->apply(semantic_op("age", 20), Gesture::kEnd).ok());
  EXPECT_EQ(editor_->undo_depth(), 1u);
  const auto gesture = editor_->face();
  Editor single(*model_, 7);
  single.set_solver(&solver_);
  ASSERT_TRUE(single.apply(semantic_op("age", 20)).ok());
  double worst = 0, ss = 0;
  for (size_t v = 0; v < gesture.size(); ++v) {
    worst = std::max(worst, (gesture[v] - single.face()[v]).norm());
    ss += (gesture[v] - single.face()[v]).squaredNorm();
  }
  // The same edit reached by another path (warm starts through 5, 10, 15 years): 0.017 mm RMS
  // here, 0.7 mm at the worst vertex (flat directions of the energy).
  EXPECT_LT(std::sqrt(ss / gesture.size()), 0.1) << "worst " << worst;
  EXPECT_FALSE(editor_->apply(semantic_op("bmi", 3), Gesture::kMove).ok());
  ASSERT_TRUE(editor_->apply(ops::Bone{1, 0, 0.5}, Gesture::kBegin).ok());
  ASSERT_TRUE(editor_->apply(ops::Bone{1, 0, 1.0}, Gesture::kEnd).ok());
  EXPECT_EQ(editor_->undo_depth(), 2u);  // the switch to anatomical mode is part of the bone edit's step
}

TEST_F(EditorTest, DragInTwoDimensionsLandsOnItsPixel) {
  View view;
  view.eye = Vec3(150, 40, 650);
  view.target = model_->mean_face[landmark("nose_tip")];
  const int v = landmark("mouth_corner_l");
  const Eigen::Vector2d px = project_to_pixels(view, editor_->face()[v]) + Eigen::Vector2d(6, -4);
  ops::Drag2d d;
  d.point.vertex = v;
  d.view = view;
  d.to_px = px;
  d.inner = 10;
  d.outer = 30;
  auto r = editor_->apply(d);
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
  ASSERT_TRUE(editor_->apply(semantic_op("age", 20)).ok());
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
  // The bones age with the face, and the skin over them goes along (E_A keeps the tissue):
  // where a sample's bone point moved over 0.5 mm the skin moved the same way, by a good share
  // of the bone's move, on both bones (measured on the fixture: skull 745 of 747 the same way,
  // 1.09 of the bone's move along it; jaw 70 of 106. The jaw's share was 52 of 66 before the
  // corpus thickened its soft tissue along the bone-to-skin direction instead of the skin's
  // normal, which changed what aging does under the chin).
  for (int bone : {0, 1}) {
    const SkinOverBone f = skin_over_bone(*model_, before, after, bones0, editor_->bones(), bone, 0.5);
    ASSERT_GT(f.moved, 10) << "samples on bone " << bone << " whose bone point moved over 0.5 mm";
    EXPECT_GT(f.same_way, 0.6 * f.moved) << "bone " << bone;
    EXPECT_GT(f.along / f.bone_move, 0.5) << "bone " << bone << ": the skin's move along the bone's, as a share of it";
  }
}

TEST_F(EditorTest, LocalSemanticEditStaysInItsRegion) {
  const auto before = editor_->face();
  const Region region{before[landmark("pogonion")], 15, 35};
  ASSERT_TRUE(editor_->apply(semantic_op("bmi", 8, ops::SemanticRegion{{landmark("pogonion"), {}, {}}, 15, 35})).ok());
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
  ASSERT_TRUE(editor_->apply(ops::BoneMove{Vec3(0, 0, 5), Vec3::Zero()}).ok());
  const auto after = editor_->face();
  const double chin = after[landmark("pogonion")].z() - before[landmark("pogonion")].z();
  EXPECT_GT(chin, 2);
  EXPECT_LT(chin, 6);
  EXPECT_LT((after[landmark("glabella")] - before[landmark("glabella")]).norm(), 0.5);
}

TEST_F(EditorTest, ABonePcaSliderChangesTheSkinOverThatBone) {
  const auto before = editor_->face();
  const BoneState bones0 = editor_->bones();
  ASSERT_TRUE(editor_->apply(ops::Bone{0, 0, 2.0}).ok());
  const auto after = editor_->face();
  // Where the skull moved, the skin over it follows (E_A keeps the tissue's thickness): at the
  // skull's samples that moved over 1 mm the skin moves the same way, by a good share; over
  // the jaw, which the skull's mode leaves, it stays.
  const SkinOverBone skull = skin_over_bone(*model_, before, after, bones0, editor_->bones(), 0, 1.0);
  ASSERT_GT(skull.moved, 50) << "skull samples that moved over 1 mm";
  EXPECT_GT(skull.same_way, 0.9 * skull.moved);
  EXPECT_GT(skull.along / skull.bone_move, 0.5) << "the skin's move along the bone's, as a share of it";
  ASSERT_GT(skull.other_samples, 0);
  EXPECT_LT(skull.other_skin / skull.other_samples, 0.5 * skull.bone_move / skull.moved);
}

TEST_F(EditorTest, BakeKeepsTheFaceAndLeavesNoEnergy) {
  const int v = landmark("nose_tip");
  ASSERT_TRUE(drag(v, editor_->face()[v] + Vec3(0, 3, 6), 15, 40).ok());
  const auto before = editor_->face();
  ASSERT_TRUE(editor_->apply(ops::Bake{}).ok());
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
  ASSERT_TRUE(drag(v, target, 15, 40).ok());
  EXPECT_LT((editor_->face()[v] - target).norm(), 1.0);
}

TEST_F(EditorTest, UndoAndRedoReproduceGeometryExactly) {
  const auto f0 = editor_->face();
  ASSERT_TRUE(editor_->apply(semantic_op("gender", 0.5)).ok());
  const auto f1 = editor_->face();
  ASSERT_TRUE(editor_->apply(ops::BoneMove{Vec3(0, -2, 3), Vec3(4, 0, 0)}).ok());  // bakes: a mode switch
  const auto f2 = editor_->face();
  const BoneState b2 = editor_->bones();
  ASSERT_TRUE(editor_->apply(ops::Undo{}).ok());
  EXPECT_EQ(editor_->face(), f1);
  ASSERT_TRUE(editor_->apply(ops::Undo{}).ok());
  EXPECT_EQ(editor_->face(), f0);
  EXPECT_FALSE(editor_->apply(ops::Undo{}).ok());
  ASSERT_TRUE(editor_->apply(ops::Redo{}).ok());
  ASSERT_TRUE(editor_->apply(ops::Redo{}).ok());
  EXPECT_EQ(editor_->face(), f2);
  EXPECT_EQ(editor_->bones().jaw, b2.jaw);
  EXPECT_FALSE(editor_->apply(ops::Redo{}).ok());
}

TEST_F(EditorTest, SymmetricDragMovesTheMirroredSideByTheMirroredAmount) {
  ASSERT_TRUE(editor_->apply(ops::Symmetry{true}).ok());
  const int l = landmark("mouth_corner_l"), r = landmark("mouth_corner_r");
  const auto before = editor_->face();
  const Vec3 d(3, 1, 2);
  ASSERT_TRUE(drag(l, before[l] + d, 10, 30).ok());
  const auto after = editor_->face();
  const Vec3 dl = after[l] - before[l], dr = after[r] - before[r];
  EXPECT_LT((dr - Vec3(-dl.x(), dl.y(), dl.z())).norm(), 0.5)
      << "left " << dl.transpose() << " right " << dr.transpose();
  EXPECT_GT(dl.norm(), 1.0);
}

// docs/design.md#symmetry: a symmetric drag is one region pair, the same whichever side is
// clicked, and each side moves as a one-sided drag of it would. The eye's inner corners, 31 mm
// apart, with 15/40 mm regions: built apart, each region's band and random holds fall in the
// other's free zone, and the clicked handle moved 3.2 mm against its mirror's 4.2, the skin
// within 15 mm of it half as far as a one-sided drag's, and the two clicks' faces were up to
// 2.0 mm apart.
TEST_F(EditorTest, ASymmetricDragIsOneRegionPairWhicheverSideIsClicked) {
  const std::vector<int>& mirror = model_->mirror;
  // The inner corners, 31 mm apart: the regions overlap. The outer ones, 87 mm apart: they do
  // not, but each one's random holds fall in the other's free zone.
  for (const char* corner : {"eye_inner_l", "eye_outer_l"}) {
    SCOPED_TRACE(corner);
    const int a = landmark(corner), b = mirror[a];
    const auto X = editor_->face();
    ASSERT_EQ(mirror[b], a);  // a pair: either click makes the same two regions
    ASSERT_GT(X[a].x(), 10.0);
    const Vec3 by(0, 3, 3);  // x = 0: the mirrored offset is the same
    const double inner = 15, outer = 40;
    auto sculpt = [&](Editor* e, int v, bool symmetry) {
      e->set_solver(&solver_);
      if (symmetry) ASSERT_TRUE(e->apply(ops::Symmetry{true}).ok());
      ops::Drag d = drag_op(v, Vec3::Zero(), inner, outer);
      d.to.reset();
      d.by = by;
      auto r = e->apply(d);
      ASSERT_TRUE(r.ok()) << r.error();
    };
    Editor left(*model_, 7), right(*model_, 7), one_a(*model_, 7), one_b(*model_, 7);  // one seed
    sculpt(&left, a, true);
    sculpt(&right, b, true);
    sculpt(&one_a, a, false);
    sculpt(&one_b, b, false);
    const auto L = left.face(), R = right.face(), A = one_a.face(), B = one_b.face();

    // The same holds and the same release of E_A whichever side is clicked; the random holds in
    // mirror pairs.
    auto holds = [&](const Editor& e) {
      std::vector<PositionTarget> h;
      for (const PositionTarget& t : e.constraints().positions)
        if (t.weight < e.options().handle_weight) h.push_back(t);
      return h;
    };
    const auto hl = holds(left), hr = holds(right);
    ASSERT_EQ(hl.size(), hr.size());
    std::set<int> held;
    for (size_t i = 0; i < hl.size(); ++i) {
      ASSERT_EQ(hl[i].vertex, hr[i].vertex);
      ASSERT_EQ(hl[i].weight, hr[i].weight);
      held.insert(hl[i].vertex);
    }
    EXPECT_EQ(left.constraints().anatomy_scale, right.constraints().anatomy_scale);
    for (const int v : held)
      if (std::min((X[v] - X[a]).norm(), (X[v] - X[b]).norm()) >= outer && mirror[mirror[v]] == v)
        EXPECT_TRUE(held.count(mirror[v])) << "vertex " << v << " is held, its mirror " << mirror[v] << " not";
    EXPECT_FALSE(held.count(a) || held.count(b));
    // A one-sided drag is the single region as before, bit for bit (sessions replay exactly).
    const auto single = drag_targets(X, a, X[a], inner, outer, one_a.options().hold_fraction, 7 + 1);
    const auto ha = holds(one_a);
    ASSERT_EQ(ha.size() + 1, single.size());
    for (size_t i = 0; i < ha.size(); ++i) {
      ASSERT_EQ(ha[i].vertex, single[i + 1].vertex);
      ASSERT_EQ(ha[i].target, single[i + 1].target);
      ASSERT_EQ(ha[i].weight, single[i + 1].weight);
    }

    // Over the region pair (within outer of either centre):
    // - left click against right click, vertex by vertex: the same edit (they differ only by the
    //   mirror map's error, |X_b - mirrored(X_a)|, in the handles' targets);
    // - each side against a one-sided drag of that side: nothing holds it back;
    // - left click against right click mirrored (x -> -x, v -> mirror[v]): the model's own
    //   symmetry, which ASymmetricDragOnASymmetricModelIsItsOwnMirrorImage bounds; here the pair
    //   adds none of its own. (On an asymmetric build one-sided drags of a and b, mirrored, were
    //   up to 3.2 mm apart at the inner corners and 1.7 mm at the outer, and so was the pair.)
    struct Stat {
      double sum = 0, max = 0;
      int n = 0;
      void add(double d) { sum += d, max = std::max(max, d), ++n; }
      double mean() const { return sum / std::max(n, 1); }
    } clicks, sides, mirrored_pair, mirrored_single;
    auto M = [](const Vec3& x) { return Vec3(-x.x(), x.y(), x.z()); };
    for (size_t v = 0; v < X.size(); ++v) {
      const double da = (X[v] - X[a]).norm(), db = (X[v] - X[b]).norm();
      if (da >= outer && db >= outer) continue;
      const int m = mirror[v];
      clicks.add((L[v] - R[v]).norm());
      sides.add((L[v] - (da <= db ? A : B)[v]).norm());
      mirrored_pair.add(((L[v] - X[v]) - M(R[m] - X[m])).norm());
      mirrored_single.add(((A[v] - X[v]) - M(B[m] - X[m])).norm());
    }
    auto mm = [](const Stat& s) {
      return "mean " + std::to_string(s.mean()) + " max " + std::to_string(s.max) + " mm";
    };
    const std::string numbers = "over " + std::to_string(clicks.n) + " vertices: clicks " + mm(clicks) +
                                "; sides against one-sided drags " + mm(sides) + "; mirrored: the pair " +
                                mm(mirrored_pair) + ", one-sided drags " + mm(mirrored_single);
    std::printf("%s %s\n", corner, numbers.c_str());
    EXPECT_LE(clicks.mean(), 0.1) << numbers;
    EXPECT_LE(clicks.max, 0.5) << numbers;
    EXPECT_LE(sides.mean(), 0.1) << numbers;
    EXPECT_LE(sides.max, 0.5) << numbers;
    // The pair adds no asymmetry of its own to the model's (here twice the one-sided mean: the
    // one-sided comparison moves one side, the pair both).
    EXPECT_LE(mirrored_pair.max, mirrored_single.max + 0.5) << numbers;
    EXPECT_LE(mirrored_pair.mean(), 2 * mirrored_single.mean() + 0.1) << numbers;

    // The clicked handle moves as far as its mirror, and the skin within the inner radius of
    // either as far as a one-sided drag moves it. (Not as far as the handle: on this model the
    // free zone of a one-sided drag of these vertices moves 0.5-1.7 mm on average for a 4.2 mm
    // handle.)
    for (const auto* F : {&L, &R}) {
      const double hand_a = ((*F)[a] - X[a]).norm(), hand_b = ((*F)[b] - X[b]).norm();
      EXPECT_NEAR(hand_a, hand_b, 0.05 * std::max(hand_a, hand_b))
          << "handles " << hand_a << " and " << hand_b << " mm";
      for (const int c : {a, b}) {
        const auto& one = c == a ? A : B;
        double moved = 0, alone = 0;
        for (size_t v = 0; v < X.size(); ++v)
          if ((X[v] - X[c]).norm() < inner) moved += ((*F)[v] - X[v]).norm(), alone += (one[v] - X[v]).norm();
        EXPECT_GT(moved, 0.9 * alone) << "within " << inner << " mm of vertex " << c << ": " << moved << " against "
                                      << alone << " mm summed";
      }
    }

    // A symmetric drag gesture moves both handles and ends on the whole op's face, bit for bit.
    Editor gesture(*model_, 7);
    gesture.set_solver(&solver_);
    ASSERT_TRUE(gesture.apply(ops::Symmetry{true}).ok());
    for (const auto& [f, g] :
         {std::pair{0.5, Gesture::kBegin}, std::pair{0.75, Gesture::kMove}, std::pair{1.0, Gesture::kEnd}})
      ASSERT_TRUE(gesture.apply(drag_op(a, X[a] + f * by, inner, outer), g).ok());
    EXPECT_EQ(gesture.face(), L);
  }
}

// docs/design.md#symmetry: on a symmetric model (the default build) a symmetric drag gives the
// mirror image of itself, and clicking either side gives the same face mirrored: the left mouth
// corner dragged 4 mm outward, its skin within 25 mm of either corner against its mirror image,
// the aims being 0.05 mm mean and 0.2 mm at worst, and the two clicks within 0.1 mm mirrored.
// What is left is the samples' rest directions, which the asymmetric bones' template sets. An
// asymmetric build (trained on the subjects alone, its patches laid out without regard to the
// mirror) gives several times more.
TEST_F(EditorTest, ASymmetricDragOnASymmetricModelIsItsOwnMirrorImage) {
  auto M = [](const Vec3& x) { return Vec3(-x.x(), x.y(), x.z()); };
  struct Figures {
    double mean = 0, max = 0, clicks = 0;
  };
  auto measure = [&](const Model& model) {
    const std::vector<int>& mirror = model.mirror;
    const int a = model.landmarks.at("mouth_corner_l"), b = mirror[a];
    auto sculpt = [&](int v) {
      Editor e(model, 7);
      e.set_solver(&solver_);
      EXPECT_TRUE(e.apply(ops::Symmetry{true}).ok());
      ops::Drag d = drag_op(v, Vec3::Zero());
      d.to.reset();
      d.by = Vec3(model.mean_face[v].x() > 0 ? 4 : -4, 0, 0);  // outward
      EXPECT_TRUE(e.apply(d).ok());
      return e.face();
    };
    const std::vector<Vec3>& X = model.mean_face;
    const std::vector<Vec3> L = sculpt(a), R = sculpt(b);
    Figures f;
    int n = 0;
    for (size_t v = 0; v < X.size(); ++v) {
      f.clicks = std::max(f.clicks, (L[v] - M(R[mirror[v]])).norm());
      if ((X[v] - X[a]).norm() >= 25 && (X[v] - X[b]).norm() >= 25) continue;
      const double e = ((L[mirror[v]] - X[mirror[v]]) - M(L[v] - X[v])).norm();
      f.mean += e, f.max = std::max(f.max, e), ++n;
    }
    f.mean /= std::max(n, 1);
    EXPECT_GT((L[a] - X[a]).norm(), 2.0);
    return f;
  };
  const Figures sym = measure(*model_), asym = measure(asymmetric());
  std::printf(
      "symmetric drag of the mouth corner, mirrored error within 25 mm: symmetric model mean %.3f max %.3f mm, "
      "the two clicks %.3f mm apart mirrored; asymmetric build %.3f / %.3f / %.3f mm\n",
      sym.mean, sym.max, sym.clicks, asym.mean, asym.max, asym.clicks);
  EXPECT_LE(sym.mean, 0.05);
  EXPECT_LE(sym.max, 0.2);
  EXPECT_LE(sym.clicks, 0.1);
  EXPECT_GT(asym.max, 2 * sym.max);
}

// A 2D drag with symmetry on drags the mirror vertex too, by the mirror image of the same
// pixel (its mirror image's projection pulled there, docs/design.md#symmetry): the mirror
// handle moves as the mirror image of the clicked one, within 20% of the drag, seen from the
// front and from the side; a gesture of it ends on the whole op's face; off, the mirror stays.
TEST_F(EditorTest, ATwoDDragWithSymmetryOnMovesTheMirrorHandleAsTheMirrorImage) {
  const int a = landmark("mouth_corner_l");
  const int m = model_->mirror[a];
  ASSERT_NE(a, m);
  const auto X = model_->mean_face;
  for (const double side : {0.0, 150.0}) {
    View view;
    view.eye = Vec3(side, 40, 650);
    view.target = X[landmark("nose_tip")];
    ops::Drag2d d;
    d.point.vertex = a;
    d.view = view;
    d.to_px = project_to_pixels(view, X[a]) + Eigen::Vector2d(8, -5);
    Editor on(*model_, 3), off(*model_, 3);
    on.set_solver(&solver_);
    off.set_solver(&solver_);
    ASSERT_TRUE(on.apply(ops::Symmetry{true}).ok());
    ASSERT_TRUE(on.apply(d).ok());
    ASSERT_TRUE(off.apply(d).ok());
    const Vec3 da = on.face()[a] - X[a], dm = on.face()[m] - X[m];
    const Vec3 mirror_da(-da.x(), da.y(), da.z());
    std::printf(
        "eye x %.0f: clicked handle %.2f mm, mirror %.2f mm, |M da - dm| %.2f mm; symmetry off: mirror %.2f mm\n", side,
        da.norm(), dm.norm(), (mirror_da - dm).norm(), (off.face()[m] - X[m]).norm());
    EXPECT_GT(da.norm(), 1.0);
    EXPECT_LT((mirror_da - dm).norm(), 0.2 * da.norm()) << "eye x " << side;
    EXPECT_LT((off.face()[m] - X[m]).norm(), 0.2 * da.norm());  // one-sided without symmetry
    EXPECT_EQ(on.constraints().projections.size(), 2u);
    // The same as a gesture: begin, move, end at the pixel.
    Editor gesture(*model_, 3);
    gesture.set_solver(&solver_);
    ASSERT_TRUE(gesture.apply(ops::Symmetry{true}).ok());
    ops::Drag2d half = d;
    half.to_px = project_to_pixels(view, X[a]) + Eigen::Vector2d(4, -2.5);
    ASSERT_TRUE(gesture.apply(half, Gesture::kBegin).ok());
    ASSERT_TRUE(gesture.apply(d, Gesture::kMove).ok());
    ASSERT_TRUE(gesture.apply(d, Gesture::kEnd).ok());
    EXPECT_EQ(gesture.face(), on.face());
  }
}

// Bones that follow the skin: with bones_follow on, a chin pulled 6 mm forward brings the jaw
// forward under it (more than the skull), through the jaw's PCA coefficients; off, as by
// default, the bones stay. Undo gives the bones back exactly; the log replays to the same face.
// How far the jaw comes depends on how much of the chin's move the skin's own subspaces take:
// on this fixture's 24 subjects the symmetric model's jaw front comes 0.29 mm and the asymmetric
// build's 0.40 mm (0.16 and 0.64 with the bone-point subspace, whose samples' bone points moved
// with the skin); on the default corpus (240) 0.48 and 0.61 mm with that subspace, before the
// mouth corners' wider band. Checked on both.
TEST_F(EditorTest, WithBonesFollowingAChinPulledForwardMovesTheJaw) {
  for (const Model* model : {&asymmetric(), static_cast<const Model*>(model_)}) {
    const bool symmetric = !model->patch_mirror.empty();
    SCOPED_TRACE(symmetric ? "symmetric" : "asymmetric");
    editor_ = std::make_unique<Editor>(*model, 7);
    editor_->set_solver(&solver_);
    const int chin = model->landmarks.at("pogonion");
    const BoneState rest = editor_->bones();
    const Vec3 to = model->mean_face[chin] + Vec3(0, 0, 6);
    ASSERT_TRUE(drag(chin, to).ok());
    EXPECT_EQ(editor_->bones().jaw, rest.jaw);  // off by default: the paper's behaviour
    ASSERT_TRUE(editor_->apply(ops::Undo{}).ok());

    ASSERT_TRUE(editor_->apply(ops::BonesFollow{true}).ok());
    EXPECT_TRUE(editor_->bones_follow());
    auto r = drag(chin, to);
    ASSERT_TRUE(r.ok()) << r.error();
    const BoneState& b = editor_->bones();
    // The jaw's front (its vertices within 15 mm of the chin's nearest jaw vertex) and the skull.
    auto mean_dz = [](const std::vector<Vec3>& now, const std::vector<Vec3>& was, const std::vector<int>& which) {
      double dz = 0;
      for (int i : which) dz += (now[i] - was[i]).z() / which.size();
      return dz;
    };
    int nearest = 0;
    for (size_t i = 0; i < rest.jaw.size(); ++i)
      if ((rest.jaw[i] - model->mean_face[chin]).norm() < (rest.jaw[nearest] - model->mean_face[chin]).norm())
        nearest = int(i);
    std::vector<int> front, skull(rest.skull.size());
    for (size_t i = 0; i < rest.jaw.size(); ++i)
      if ((rest.jaw[i] - rest.jaw[nearest]).norm() < 15) front.push_back(int(i));
    for (size_t i = 0; i < skull.size(); ++i) skull[i] = int(i);
    const double jaw_dz = mean_dz(b.jaw, rest.jaw, front), skull_dz = mean_dz(b.skull, rest.skull, skull);
    double coefficients = 0;
    for (int k = 0; k < int(model->jaw.variance.size()); ++k) coefficients += std::abs(editor_->bone_coefficient(1, k));
    std::printf(
        "chin +6 mm with bones following: the jaw's front %.2f mm forward, the skull %.2f mm; |jaw pc|_1 %.2f; "
        "%d GN its, %.0f ms\n",
        jaw_dz, skull_dz, coefficients, r->gn_iterations, r->solve_ms);
    EXPECT_GT(jaw_dz, 0.2);  // measured 0.29 (symmetric) and 0.40 mm
    EXPECT_GT(jaw_dz, 2 * std::abs(skull_dz));
    EXPECT_GT(editor_->face()[chin].z() - model->mean_face[chin].z(), 5.0);  // and the chin still lands

    const std::vector<Vec3> face = editor_->face();
    ASSERT_TRUE(editor_->apply(ops::Undo{}).ok());
    EXPECT_EQ(editor_->bones().jaw, rest.jaw);
    EXPECT_EQ(editor_->bones().skull, rest.skull);
    Editor replayed(*model, 7);
    replayed.set_solver(&solver_);
    ASSERT_TRUE(editor_->apply(ops::Redo{}).ok());
    for (const EditOp& op : editor_->log()) ASSERT_TRUE(replayed.apply(op).ok());
    EXPECT_EQ(replayed.face(), face);
    EXPECT_EQ(replayed.bones().jaw, editor_->bones().jaw);
  }
}

// With the bones following, an op's energy is the joint one (the skin's E plus the terms of the
// bones' fit: E_A at full weight inside the drags' regions, the prior on the coefficients), and
// it falls from the op's start like any solve's: after a chin pulled 10 mm forward has moved the
// jaw's coefficients, a 0.5 mm nudge of the nose starts from those terms too. (Reported against
// the skin's E alone at the start, the nudge "raised" the energy from 6,858 to 40,738 on this
// model, and the random-edit soak failed on such ops.)
TEST_F(EditorTest, WithBonesFollowingAnOpsEnergyFallsFromItsStart) {
  ASSERT_TRUE(editor_->apply(ops::BonesFollow{true}).ok());
  const int chin = model_->landmarks.at("pogonion"), nose = model_->landmarks.at("nose_tip");
  auto pulled = drag(chin, model_->mean_face[chin] + Vec3(0, 0, 10));
  ASSERT_TRUE(pulled.ok()) << pulled.error();
  double coefficients = 0;
  for (int k = 0; k < int(model_->jaw.variance.size()); ++k) coefficients += std::abs(editor_->bone_coefficient(1, k));
  EXPECT_GT(coefficients, 0.1);
  auto nudged = drag(nose, editor_->face()[nose] + Vec3(0, 0, 0.5));
  ASSERT_TRUE(nudged.ok()) << nudged.error();
  std::printf("with bones following (|jaw pc|_1 %.2f): the chin's E %.1f -> %.1f, the nose nudge's %.1f -> %.1f\n",
              coefficients, pulled->energy_before, pulled->energy_after, nudged->energy_before, nudged->energy_after);
  for (const OpReport* r : {&*pulled, &*nudged}) EXPECT_LE(r->energy_after, r->energy_before * (1 + 1e-6));
}

TEST_F(EditorTest, RandomFacesAreReproducibleAndWithinTheCorpus) {
  const auto mean = editor_->face();
  ASSERT_TRUE(editor_->apply(ops::Random{11, 1.0}).ok());
  const auto a = editor_->face();
  Editor other(*model_, 7);
  other.set_solver(&solver_);
  ASSERT_TRUE(other.apply(ops::Random{11, 1.0}).ok());
  EXPECT_EQ(other.face(), a);
  ASSERT_TRUE(other.apply(ops::Random{12, 1.0}).ok());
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
  EXPECT_FALSE(drag(-1, Vec3::Zero(), 10, 20).ok());
  EXPECT_FALSE(drag(0, Vec3(std::nan(""), 0, 0), 10, 20).ok());
  EXPECT_FALSE(drag(0, Vec3::Zero(), 20, 10).ok());
  EXPECT_FALSE(editor_->apply(semantic_op("wisdom", 1)).ok());
  EXPECT_FALSE(editor_->apply(ops::Bone{0, 999, 1}).ok());
  EXPECT_FALSE(editor_->apply(ops::Bone{2, 0, 1}).ok());
  EXPECT_FALSE(editor_->apply(ops::Undo{}).ok());
  // Finite but far past any face: a target 1e308 mm away, a slider at 1000 times its range.
  auto far = drag(0, Vec3(1e308, 1e308, 1e308));
  ASSERT_FALSE(far.ok());
  EXPECT_NE(far.error().find("from the head"), std::string::npos) << far.error();
  EXPECT_FALSE(drag(0, Vec3(0, 0, 2000)).ok());                                  // 2 m: more than 3 head sizes
  EXPECT_TRUE(validate_edit_op(drag_op(0, Vec3(0, 0, 300)), *model_, "").ok());  // 30 cm out: allowed
  EXPECT_FALSE(editor_->apply(semantic_op("age", 1e6)).ok());
  EXPECT_FALSE(editor_->apply(ops::Bone{0, 0, 1e3}).ok());
  EXPECT_FALSE(editor_->apply(ops::BoneMove{Vec3(0, 0, 1e4), Vec3::Zero()}).ok());
  EXPECT_EQ(editor_->face(), f0);
  EXPECT_EQ(editor_->undo_depth(), 0u);
  EXPECT_TRUE(editor_->log().empty());
}

// A solver that fails on demand: what a device lost mid-edit looks like to the editor.
class FailingSolver : public Solver {
 public:
  explicit FailingSolver(Solver* inner) : inner_(inner) {}
  const char* name() const override { return "failing"; }
  Result<SolveReport> solve(const Model& m, const BoneState& b, const ConstraintSet& c, std::vector<PatchParams>* p,
                            const SolveOptions& o) override {
    if (fail_) {
      for (PatchParams& q : *p) q.t += Vec3(1, 0, 0);  // a half-done solve
      return fail("device lost");
    }
    auto r = inner_->solve(m, b, c, p, o);
    if (r && overflow_) {  // "succeeds" with an overflowed result
      (*p)[0].t.x() = std::numeric_limits<double>::infinity();
      r->final_energy = std::numeric_limits<double>::quiet_NaN();
    }
    return r;
  }
  bool fail_ = false, overflow_ = false;

 private:
  Solver* inner_;
};

TEST_F(EditorTest, AnOpWhoseSolveFailsLeavesNoUndoStepAndNoChange) {
  FailingSolver solver(&solver_);
  editor_->set_solver(&solver);
  ASSERT_TRUE(editor_->apply(semantic_op("age", 10)).ok());
  const auto f1 = editor_->face();
  const auto params = editor_->params();
  const size_t depth = editor_->undo_depth();
  // A drag switches to direct mode, which bakes the age edit first; then its solve fails.
  solver.fail_ = true;
  const int v = landmark("nose_tip");
  auto r = drag(v, f1[v] + Vec3(0, 0, 5));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("device lost"), std::string::npos) << r.error();
  EXPECT_EQ(editor_->face(), f1);
  EXPECT_EQ(editor_->mode(), EditMode::kSemantic);  // not baked
  EXPECT_EQ(editor_->slider("age"), 10);
  EXPECT_EQ(editor_->undo_depth(), depth);
  EXPECT_EQ(editor_->log().size(), 1u);
  for (size_t k = 0; k < params.size(); ++k) ASSERT_EQ(editor_->params()[k].t, params[k].t);
  // Nor does a failed gesture move: the gesture goes on from where it was.
  solver.fail_ = false;
  ASSERT_TRUE(drag(v, f1[v] + Vec3(0, 0, 2), 15, 40, Gesture::kBegin).ok());
  const auto f2 = editor_->face();
  solver.fail_ = true;
  EXPECT_FALSE(drag(v, f1[v] + Vec3(0, 0, 4), 15, 40, Gesture::kMove).ok());
  EXPECT_EQ(editor_->face(), f2);
  solver.fail_ = false;
  EXPECT_TRUE(drag(v, f1[v] + Vec3(0, 0, 4), 15, 40, Gesture::kEnd).ok());
  // A solve that "succeeds" with a non-finite energy is an error too, not "solved".
  const auto f3 = editor_->face();
  solver.overflow_ = true;
  auto nan = drag(v, f1[v] + Vec3(0, 0, 6));
  ASSERT_FALSE(nan.ok());
  EXPECT_NE(nan.error().find("diverged"), std::string::npos) << nan.error();
  EXPECT_EQ(editor_->face(), f3);
  solver.overflow_ = false;
  // And the bake the failed drag began was undone with it: undo now returns to the age edit.
  ASSERT_TRUE(editor_->apply(ops::Undo{}).ok());
  EXPECT_EQ(editor_->face(), f1);
  EXPECT_EQ(editor_->mode(), EditMode::kSemantic);
}

TEST_F(EditorTest, EveryOpRoundTripsThroughJson) {
  View view;
  view.eye = Vec3(150.25, 40, 650);
  ops::Drag by = drag_op(3, Vec3::Zero());
  by.to.reset();
  by.by = Vec3(0.1, -0.2, 1.0 / 3);
  ops::Drag2d d2;
  d2.point.near = Vec3(1, 2, 3);
  d2.view = view;
  d2.to_px = {420.5, 455};
  const std::vector<EditOp> all = {ops::Mode{EditMode::kAnatomical},
                                   drag_op(5, Vec3(1, 2, 3), 12, 30),
                                   by,
                                   d2,
                                   semantic_op("bmi", 6.1, ops::SemanticRegion{{{}, "pogonion", {}}, 15, 35}),
                                   ops::Bone{1, 2, -0.75},
                                   ops::BoneMove{Vec3(0, 0, 3), Vec3(4, 0, 0)},
                                   ops::Bake{},
                                   ops::Symmetry{true},
                                   ops::Undo{},
                                   ops::Redo{},
                                   ops::Random{12, 0.5},
                                   ops::BonesFollow{true}};
  std::set<size_t> kinds;
  for (const EditOp& op : all) kinds.insert(op.index());
  ASSERT_EQ(kinds.size(), std::variant_size_v<EditOp>);  // every kind of op
  for (const EditOp& op : all) {
    const nlohmann::json j = edit_op_to_json(op);
    auto back = edit_op_from_json(j, "op 0");
    ASSERT_TRUE(back.ok()) << back.error();
    EXPECT_EQ(back->index(), op.index());
    EXPECT_EQ(edit_op_to_json(*back).dump(), j.dump());
  }
  // Checked against the model: the same one-line errors as a script's.
  auto bad =
      read_edit_op(nlohmann::json::parse(R"({"op": "drag", "vertex": 999999, "to": [0, 0, 0]})"), *model_, "op 4");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().rfind("op 4 (drag): vertex 999999 out of range", 0), 0u) << bad.error();
  auto nan = edit_op_from_json(nlohmann::json::parse(R"({"op": "semantic", "feature": "age", "value": "x"})"), "op 1");
  ASSERT_FALSE(nan.ok());
  EXPECT_EQ(nan.error(), "op 1 (semantic): \"value\" must be a finite number");
}

// A glTF's character code nested 200,000 levels deep (a hostile file) is refused with a line
// naming the op, without the reader recursing into it.
TEST_F(EditorTest, ADeeplyNestedCharacterCodeIsRefused) {
  const std::string path = (std::filesystem::temp_directory_path() / "facesculpt-deep.gltf").string();
  {
    std::ofstream f(path);
    f << R"({"asset": {"version": "2.0", "extras": {"facesculpt": {"format": "facesculpt-character", "version": 1,
          "session": {"format": "facesculpt-session", "version": 1, "model": "m", "ops": [)";
    f << std::string(200000, '[') << std::string(200000, ']') << "]}}}}}";
  }
  auto s = read_session(path, *model_, "m");
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("op 0"), std::string::npos) << s.error();
  std::filesystem::remove(path);
}

TEST_F(EditorTest, ASessionReplaysToTheSameFaceBitForBit) {
  const int v = landmark("nose_tip");
  ASSERT_TRUE(editor_->apply(ops::Symmetry{true}).ok());
  ASSERT_TRUE(drag(v, editor_->face()[v] + Vec3(0, 2, 6)).ok());
  ASSERT_TRUE(editor_->apply(semantic_op("age", 15)).ok());
  ASSERT_TRUE(editor_->apply(ops::Undo{}).ok());
  ASSERT_TRUE(editor_->apply(ops::BoneMove{Vec3(0, 0, 2), Vec3::Zero()}).ok());
  const std::string path = ::testing::TempDir() + "/editor_test.session";
  const Session saved = session_of(*editor_, "model-id", "cpu");
  ASSERT_TRUE(write_session(path, saved).ok());
  auto s = read_session(path, *model_, "model-id");
  ASSERT_TRUE(s.ok()) << s.error();
  EXPECT_EQ(s->ops.size(), 5u);
  EXPECT_FALSE(read_session(path, *model_, "another-model").ok());
  Editor again(*model_, s->seed);
  again.set_solver(&solver_);
  ASSERT_TRUE(replay(&again, s->ops).ok());
  EXPECT_EQ(face_hash(again.face()), s->face);
  EXPECT_EQ(again.undo_depth(), editor_->undo_depth());
  // reset() is a fresh editor: the same replay again gives the same face.
  ASSERT_TRUE(again.reset(s->seed).ok());
  Editor fresh(*model_, s->seed);
  EXPECT_EQ(again.face(), fresh.face());
  EXPECT_TRUE(again.log().empty());
  ASSERT_TRUE(replay(&again, s->ops).ok());
  EXPECT_EQ(face_hash(again.face()), s->face);
}

}  // namespace
}  // namespace facesculpt
