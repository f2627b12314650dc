// The studio's 3D-view controller (ui/studio/viewport.h) driven by synthetic input events, with
// a real Editor on the CPU solver over the fixture model: the ops it emits, with their gestures,
// and the face they make (docs/studio.md#structure).
#include <gtest/gtest.h>

#include <memory>

#include "model/model_io.h"
#include "solver/gauss_newton.h"
#include "viewport.h"

namespace facesculpt {
namespace {

using Px = Eigen::Vector2d;

double max_distance(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, (a[i] - b[i]).norm());
  return d;
}

class ViewportTest : public ::testing::Test, public PickTargets {
 protected:
  static void SetUpTestSuite() {
    auto m = load_model(TEST_MODEL);
    ASSERT_TRUE(m.ok()) << m.error();
    model_ = new Model(std::move(*m));
  }
  static void TearDownTestSuite() { delete model_; }

  void SetUp() override {
    editor_ = std::make_unique<Editor>(*model_);
    editor_->set_solver(&solver_);
    refresh();
  }
  // What the studio's SceneMeshes keeps: the face and the jaw as drawn, with their BVHs.
  void refresh() {
    face_ = editor_->face();
    face_bvh_ = std::make_unique<TriangleBvh>(face_, triangulate(model_->faces));
    jaw_drawn_ = editor_->bones().jaw;
    for (Vec3& v : jaw_drawn_) v.x() += kBonesBeside;
    jaw_bvh_ = std::make_unique<TriangleBvh>(jaw_drawn_, model_->jaw.triangles);
  }
  View view() const { return camera_view(editor_->model(), 1280, 800, camera_); }
  // PickTargets, counting what the viewport asks for.
  const std::vector<Vec3>* face() override { return ++face_asked_, &face_; }
  const TriangleBvh* face_bvh() override { return face_bvh_.get(); }
  const TriangleBvh* jaw_bvh() override { return jaw_bvh_.get(); }
  Scene scene() { return {view(), this, editor_->jaw_translate(), editor_->jaw_rotate_deg(), editor_->symmetry()}; }
  Px pixel_of(const Vec3& x) const { return project_to_pixels(view(), x) + Px(kPanelWidth, 0); }

  // Applies the edits asked for, as the studio's Workspace does; they must all succeed.
  std::vector<EditRequest> apply(const std::vector<Action>& actions) {
    std::vector<EditRequest> edits;
    for (const Action& a : actions)
      if (auto* e = std::get_if<EditRequest>(&a)) {
        auto r = editor_->apply(e->op, e->gesture);
        EXPECT_TRUE(r.ok()) << edit_op_name(e->op) << ": " << r.error();
        edits.push_back(*e);
      }
    refresh();
    return edits;
  }
  std::vector<EditRequest> feed(const InputEvent& e) { return apply(viewport_.handle(e, scene(), &camera_, &tool_)); }
  std::vector<EditRequest> frame() {
    auto move = viewport_.frame();
    return move ? apply({*move}) : std::vector<EditRequest>{};
  }
  // A left drag from `from` by `by` pixels in `steps` moves, a frame after each: every edit.
  std::vector<EditRequest> drag(const Px& from, const Px& by, int steps = 4) {
    std::vector<EditRequest> all = feed(InputEvent::press(Button::kLeft, from));
    for (int i = 1; i <= steps; ++i) {
      for (auto& e : feed(InputEvent::move(from + by * i / steps))) all.push_back(e);
      for (auto& e : frame()) all.push_back(e);
    }
    for (auto& e : feed(InputEvent::release(Button::kLeft, from + by))) all.push_back(e);
    return all;
  }

  static Model* model_;
  GaussNewtonSolver solver_;
  std::unique_ptr<Editor> editor_;
  std::vector<Vec3> face_, jaw_drawn_;
  std::unique_ptr<TriangleBvh> face_bvh_, jaw_bvh_;
  int face_asked_ = 0;
  Viewport viewport_;
  Camera camera_;
  DragTool tool_;
};
Model* ViewportTest::model_ = nullptr;

TEST_F(ViewportTest, DragOnTheNoseTipMovesItTowardTheDrag) {
  const int nose = model_->landmarks.at("nose_tip");
  const std::vector<Vec3> before = face_;
  const Px p0 = pixel_of(face_[nose]);
  EXPECT_TRUE(feed(InputEvent::press(Button::kLeft, p0)).empty());
  const int picked = viewport_.state().vertex;
  ASSERT_GE(picked, 0);
  EXPECT_LT((before[picked] - before[nose]).norm(), 2.0);
  EXPECT_TRUE(feed(InputEvent::move(p0 + Px(1.5, 0))).empty()) << "within the 2 px slop: still a click";
  auto begin = feed(InputEvent::move(p0 + Px(10, 0)));
  ASSERT_EQ(begin.size(), 1u);
  EXPECT_EQ(begin[0].gesture, Gesture::kBegin);
  const auto* d = std::get_if<ops::Drag>(&begin[0].op);
  ASSERT_TRUE(d && d->point.vertex && d->to);
  EXPECT_EQ(*d->point.vertex, picked);
  EXPECT_EQ(d->inner, 15);
  EXPECT_EQ(d->outer, 40);
  EXPECT_TRUE(frame().empty()) << "the beginning solved this frame already";
  // Once the press has picked, the gesture's frames pick nothing: no face comes to the host.
  const int asked = face_asked_;
  EXPECT_EQ(viewport_.focus(scene()), picked);
  for (int i = 0; i < 2; ++i) {  // the mouse still: the gesture goes on converging
    auto move = frame();
    ASSERT_EQ(move.size(), 1u);
    EXPECT_EQ(move[0].gesture, Gesture::kMove);
  }
  EXPECT_TRUE(feed(InputEvent::move(p0 + Px(20, 0))).empty());
  EXPECT_EQ(frame().size(), 1u);
  EXPECT_EQ(face_asked_, asked) << "a frame of the gesture asked for the face";
  auto end = feed(InputEvent::release(Button::kLeft, p0 + Px(20, 0)));
  ASSERT_EQ(end.size(), 1u);
  EXPECT_EQ(end[0].gesture, Gesture::kEnd);
  const auto& final_op = std::get<ops::Drag>(end[0].op);
  const Vec3 expected = unproject(view(), view_pixel(p0 + Px(20, 0)), ndc_depth(view(), before[picked]));
  EXPECT_LT((*final_op.to - expected).norm(), 1e-9);
  EXPECT_FALSE(viewport_.frame()) << "the gesture ended";
  // One undo step, one logged op; the nose tip moved several mm, toward screen right (+x).
  EXPECT_EQ(editor_->undo_depth(), 1u);
  ASSERT_EQ(editor_->log().size(), 1u);
  EXPECT_TRUE(std::holds_alternative<ops::Drag>(editor_->log()[0]));
  const Vec3 moved = face_[nose] - before[nose], wanted = expected - before[picked];
  EXPECT_GT(wanted.norm(), 8.0);
  EXPECT_GT(moved.norm(), 5.0);
  EXPECT_GT(moved.dot(wanted.normalized()), 0.9 * moved.norm());
  EXPECT_GT(moved.x(), 5.0);
}

TEST_F(ViewportTest, CtrlZBringsTheFaceBackAndCtrlShiftZRedoes) {
  const std::vector<Vec3> before = face_;
  const int nose = model_->landmarks.at("nose_tip");
  ASSERT_FALSE(drag(pixel_of(face_[nose]), Px(0, -20)).empty());
  const std::vector<Vec3> dragged = face_;
  ASSERT_GT(max_distance(dragged, before), 5.0);
  EXPECT_TRUE(feed(InputEvent::key_down(Key::kZ, false, false)).empty()) << "Z alone is no shortcut";
  auto undo = feed(InputEvent::key_down(Key::kZ, true, false));
  ASSERT_EQ(undo.size(), 1u);
  EXPECT_TRUE(std::holds_alternative<ops::Undo>(undo[0].op));
  EXPECT_LT(max_distance(face_, before), 1e-9);
  auto redo = feed(InputEvent::key_down(Key::kZ, true, true));
  ASSERT_EQ(redo.size(), 1u);
  EXPECT_TRUE(std::holds_alternative<ops::Redo>(redo[0].op));
  EXPECT_LT(max_distance(face_, dragged), 1e-9);
  EXPECT_EQ(editor_->log().size(), 3u);  // drag, undo, redo: the session
  // Ctrl+Z in the middle of a drag undoes what the drag did so far and drops it.
  const Px p0 = pixel_of(face_[nose]);
  feed(InputEvent::press(Button::kLeft, p0));
  ASSERT_EQ(feed(InputEvent::move(p0 + Px(15, 0))).size(), 1u);
  ASSERT_EQ(feed(InputEvent::key_down(Key::kZ, true, false)).size(), 1u);
  EXPECT_LT(max_distance(face_, dragged), 1e-9) << "back to the face before this drag";
  EXPECT_FALSE(viewport_.frame());
  EXPECT_TRUE(feed(InputEvent::release(Button::kLeft, p0 + Px(30, 0))).empty());
  EXPECT_FALSE(editor_->in_gesture());
}

TEST_F(ViewportTest, TheWheelScalesTheRegionAndTheNextDragUsesIt) {
  EXPECT_TRUE(feed(InputEvent::scroll(1, false)).empty());
  EXPECT_NEAR(tool_.inner, 15 * 1.1, 1e-12);
  EXPECT_NEAR(tool_.outer, 40 * 1.1, 1e-12);
  feed(InputEvent::scroll(1, false));
  EXPECT_NEAR(tool_.inner, 15 * 1.21, 1e-12);
  EXPECT_NEAR(tool_.outer, 40 * 1.21, 1e-12);
  feed(InputEvent::scroll(-1, false));
  EXPECT_NEAR(tool_.inner, 16.5, 1e-12);
  feed(InputEvent::scroll(1, true));  // Ctrl: zoom, the region as it was
  EXPECT_NEAR(camera_.distance, 900, 1e-9);
  EXPECT_NEAR(tool_.inner, 16.5, 1e-12);
  const int nose = model_->landmarks.at("nose_tip");
  auto edits = drag(pixel_of(face_[nose]), Px(15, 0));
  ASSERT_GE(edits.size(), 2u);
  for (const EditRequest& e : {edits.front(), edits.back()}) {
    const auto& d = std::get<ops::Drag>(e.op);
    EXPECT_NEAR(d.inner, 16.5, 1e-12);
    EXPECT_NEAR(d.outer, 44, 1e-12);
  }
  EXPECT_EQ(edits.front().gesture, Gesture::kBegin);
  EXPECT_EQ(edits.back().gesture, Gesture::kEnd);
}

TEST_F(ViewportTest, ATwoDDragPullsTheProjectionToTheReleasePixel) {
  tool_.two_d = true;
  const int nose = model_->landmarks.at("nose_tip");
  const Px p0 = pixel_of(face_[nose]), to = p0 + Px(25, 0);
  const std::vector<Vec3> start = face_;
  feed(InputEvent::press(Button::kLeft, p0));
  const int picked = viewport_.state().vertex;
  EXPECT_TRUE(feed(InputEvent::move(to)).empty()) << "solved on release only";
  EXPECT_FALSE(viewport_.frame());
  auto edits = feed(InputEvent::release(Button::kLeft, to));
  ASSERT_EQ(edits.size(), 1u);
  EXPECT_EQ(edits[0].gesture, Gesture::kWhole);
  const auto* d = std::get_if<ops::Drag2d>(&edits[0].op);
  ASSERT_TRUE(d);
  EXPECT_EQ(*d->point.vertex, picked);
  EXPECT_LT((d->to_px - view_pixel(to)).norm(), 1e-12);
  const double before = (pixel_of(start[picked]) - to).norm(), after = (pixel_of(face_[picked]) - to).norm();
  EXPECT_LT(after, before - 10) << "from " << before << " px to " << after << " px";
}

TEST_F(ViewportTest, LeftDragOnTheJawMovesItInTheViewPlane) {
  int front = 0;  // the chin's most forward vertex: nothing hides it
  for (size_t v = 0; v < jaw_drawn_.size(); ++v)
    if (jaw_drawn_[v].z() > jaw_drawn_[front].z()) front = int(v);
  const Px p0 = pixel_of(jaw_drawn_[front]);
  feed(InputEvent::press(Button::kLeft, p0));
  ASSERT_TRUE(viewport_.state().jaw);
  EXPECT_EQ(viewport_.state().vertex, -1);
  EXPECT_TRUE(feed(InputEvent::move(p0 + Px(0, 20))).empty()) << "the jaw moves on release";
  auto edits = feed(InputEvent::release(Button::kLeft, p0 + Px(0, 20)));
  ASSERT_EQ(edits.size(), 1u);
  const auto* m = std::get_if<ops::BoneMove>(&edits[0].op);
  ASSERT_TRUE(m);
  EXPECT_LT(m->translate.y(), -8.0);  // pixel rows go down
  EXPECT_LT(std::abs(m->translate.x()), 1.0);
  EXPECT_LT((editor_->jaw_translate() - m->translate).norm(), 1e-9);
}

TEST_F(ViewportTest, ClicksKeysAndViewGestures) {
  const int nose = model_->landmarks.at("nose_tip");
  const Px p0 = pixel_of(face_[nose]);
  EXPECT_TRUE(drag(p0, Px(1, 1), 1).empty()) << "a click is no edit";
  EXPECT_TRUE(drag(Px(kPanelWidth + 5, 5), Px(40, 0)).empty()) << "nothing under the press";
  EXPECT_EQ(editor_->log().size(), 0u);
  // Right-drag turns the view, middle-drag pans it; neither edits.
  feed(InputEvent::press(Button::kRight, p0));
  EXPECT_TRUE(feed(InputEvent::move(p0 + Px(100, 0))).empty());
  feed(InputEvent::release(Button::kRight, p0 + Px(100, 0)));
  EXPECT_NEAR(camera_.yaw, -0.5, 1e-12);
  feed(InputEvent::press(Button::kMiddle, p0));
  feed(InputEvent::move(p0 + Px(0, 10)));
  feed(InputEvent::release(Button::kMiddle, p0 + Px(0, 10)));
  EXPECT_NEAR(camera_.pan.norm(), 10, 1e-9);
  EXPECT_TRUE(viewport_.state().cursor.has_value());
  auto bake = feed(InputEvent::key_down(Key::kB, false, false));
  ASSERT_EQ(bake.size(), 1u);
  EXPECT_TRUE(std::holds_alternative<ops::Bake>(bake[0].op));
  auto sym = feed(InputEvent::key_down(Key::kS, false, false));
  ASSERT_EQ(sym.size(), 1u);
  EXPECT_TRUE(std::get<ops::Symmetry>(sym[0].op).on);
  EXPECT_TRUE(editor_->symmetry());
  EXPECT_FALSE(
      std::get<ops::Symmetry>(std::get<EditRequest>(viewport_.handle(InputEvent::key_down(Key::kS, false, false),
                                                                     scene(), &camera_, &tool_)[0])
                                  .op)
          .on);
  auto quit = [&](Key k, bool ctrl) {
    auto a = viewport_.handle(InputEvent::key_down(k, ctrl, false), scene(), &camera_, &tool_);
    return a.size() == 1 && std::holds_alternative<Quit>(a[0]);
  };
  EXPECT_TRUE(quit(Key::kEscape, false));
  EXPECT_TRUE(quit(Key::kQ, true));
  EXPECT_FALSE(quit(Key::kQ, false));
}

TEST(ReachesView, ThePanelKeepsWhatItWants) {
  const auto press = InputEvent::press(Button::kLeft, Px(10, 10)),
             release = InputEvent::release(Button::kLeft, Px(10, 10));
  const auto key = InputEvent::key_down(Key::kS, false, false);
  EXPECT_FALSE(reaches_view(press, true, false));
  EXPECT_TRUE(reaches_view(press, false, true));
  EXPECT_TRUE(reaches_view(release, true, true)) << "a drag begun in the view ends there";
  EXPECT_FALSE(reaches_view(key, false, true)) << "typing S in a text box is not symmetry";
  EXPECT_TRUE(reaches_view(key, true, false));
}

}  // namespace
}  // namespace facesculpt
