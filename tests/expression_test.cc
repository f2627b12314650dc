// The ICT expressions on the model's faces (docs/design.md#expressions): they close the lids,
// open the lips without crossing them, mirror left and right, and carry onto a face that is not
// the mean with the same properties.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "bvh.h"
#include "corpus/face_openings.h"
#include "editor/editor.h"
#include "editor/face_export.h"
#include "model/deformation_transfer.h"
#include "model_fixture.h"
#include "solver/gauss_newton.h"

namespace facesculpt {
namespace {

const Expression* find(const Model& m, const std::string& name) {
  for (const Expression& e : m.expressions)
    if (e.name == name) return &e;
  return nullptr;
}

std::vector<Vec3> plus(const std::vector<Vec3>& V, const std::vector<Vec3>& d, double w = 1) {
  std::vector<Vec3> out(V.size());
  for (size_t v = 0; v < V.size(); ++v) out[v] = V[v] + w * d[v];
  return out;
}

// The eye's open height seen from the front (mm); side 0 the subject's left.
double eye_gap(const Model& m, const std::vector<Vec3>& V, int side) {
  const char* sfx = side == 0 ? "_l" : "_r";
  const TriangleBvh bvh(V, triangulate(m.faces));
  return eye_aperture(bvh, V[m.landmarks.at(std::string("eye_inner") + sfx)],
                      V[m.landmarks.at(std::string("eye_outer") + sfx)])
      .gap_mm;
}

// The smallest height of the upper lip's rim over the lower lip's at the same x, over the
// mouth's inner 80% (negative: they cross), and that height at the midline.
void lip_heights(const Model& m, const std::vector<Vec3>& V, double* least, double* middle) {
  const int inner[2] = {m.landmarks.at("eye_inner_l"), m.landmarks.at("eye_inner_r")};
  const int outer[2] = {m.landmarks.at("eye_outer_l"), m.landmarks.at("eye_outer_r")};
  auto o = find_face_openings({V, m.faces}, inner, outer, m.landmarks.at("mouth_corner_l"),
                              m.landmarks.at("mouth_corner_r"));
  ASSERT_TRUE(o.ok()) << o.error();
  const double half = 0.5 * std::abs(V[m.landmarks.at("mouth_corner_l")].x() - V[m.landmarks.at("mouth_corner_r")].x());
  auto lower_y = [&](double x) {
    double best_y = 0, best = 1e9;
    for (size_t k = 0; k + 1 < o->lower_lip.size(); ++k) {
      const Vec3 &p = V[o->lower_lip[k]], &q = V[o->lower_lip[k + 1]];
      if ((p.x() - x) * (q.x() - x) <= 0 && std::abs(q.x() - p.x()) > 1e-9)
        return p.y() + (q.y() - p.y()) * (x - p.x()) / (q.x() - p.x());
      double d = std::min(std::abs(p.x() - x), std::abs(q.x() - x));
      if (d < best) best = d, best_y = std::abs(p.x() - x) < std::abs(q.x() - x) ? p.y() : q.y();
    }
    return best_y;
  };
  *least = 1e9;
  *middle = 0;
  double mid_x = 1e9;
  for (int v : o->upper_lip) {
    if (std::abs(V[v].x()) > 0.8 * half) continue;
    const double h = V[v].y() - lower_y(V[v].x());
    *least = std::min(*least, h);
    if (std::abs(V[v].x()) < mid_x) mid_x = std::abs(V[v].x()), *middle = h;
  }
}

class ExpressionTest : public ModelTest {};

TEST_F(ExpressionTest, TheModelCarriesTheFiftyThreeArkitShapes) {
  ASSERT_EQ(model_->expressions.size(), 53u);
  for (const char* name :
       {"jawOpen", "eyeBlink_L", "eyeBlink_R", "mouthSmile_L", "mouthFunnel", "browInnerUp_R", "noseSneer_L"})
    EXPECT_NE(find(*model_, name), nullptr) << name;
  // Each moves the face by millimetres somewhere (none is empty).
  for (const Expression& e : model_->expressions) {
    double most = 0;
    for (const Vec3& d : e.delta) most = std::max(most, d.norm());
    EXPECT_GT(most, 1.5) << e.name;
  }
}

TEST_F(ExpressionTest, EyeBlinkClosesTheLidsOfItsEyeOnly) {
  for (int side = 0; side < 2; ++side) {
    const Expression* blink = find(*model_, side == 0 ? "eyeBlink_L" : "eyeBlink_R");
    ASSERT_NE(blink, nullptr);
    const auto closed = plus(model_->mean_face, blink->delta);
    const double open = eye_gap(*model_, model_->mean_face, side);
    EXPECT_GT(open, 5.0) << "side " << side;
    EXPECT_LT(eye_gap(*model_, closed, side), 1.0) << "side " << side;
    EXPECT_GT(eye_gap(*model_, closed, 1 - side), open - 0.5) << "the other eye stays open";
  }
}

TEST_F(ExpressionTest, JawOpenOpensTheLipsWithoutCrossingThem) {
  const Expression* open = find(*model_, "jawOpen");
  ASSERT_NE(open, nullptr);
  double least = 0, middle = 0;
  lip_heights(*model_, model_->mean_face, &least, &middle);
  EXPECT_LT(middle, 2.0);  // closed at rest
  for (double w : {0.25, 0.5, 1.0}) {
    lip_heights(*model_, plus(model_->mean_face, open->delta, w), &least, &middle);
    EXPECT_GT(least, 0.0) << "weight " << w;
    EXPECT_GT(middle, 10.0 * w) << "weight " << w;
  }
}

TEST_F(ExpressionTest, LeftAndRightShapesMirrorEachOther) {
  int pairs = 0;
  for (const Expression& l : model_->expressions) {
    const std::string other = mirror_name(l.name);
    if (other.empty() || l.name > other) continue;
    ++pairs;
    const Expression* r = find(*model_, other);
    ASSERT_NE(r, nullptr) << l.name;
    double worst = 0;
    for (size_t v = 0; v < l.delta.size(); ++v) {
      const Vec3& d = r->delta[model_->mirror[v]];
      worst = std::max(worst, (l.delta[v] - Vec3(-d.x(), d.y(), d.z())).norm());
    }
    EXPECT_LT(worst, 1.0) << l.name;
  }
  EXPECT_EQ(pairs, 22);  // 20 _L/_R pairs, mouthLeft/Right, jawLeft/Right
}

TEST_F(ExpressionTest, JawOpenTurnsTheChinAboutTheExportedJawJoint) {
  // The chin's motion in jawOpen is, within a small part of it, a turn about the skin's jaw
  // joint, the turn that the jaw, lower teeth and tongue carry as their jawOpen target.
  GaussNewtonSolver solver;
  Editor editor(*model_, 1, EditorOptions{});
  editor.set_solver(&solver);
  const ExportedHead h = exported_head(editor);
  const Expression* open = find(*model_, "jawOpen");
  ASSERT_NE(open, nullptr);
  double miss = 0, motion = 0;
  const Eigen::Matrix3d R = jaw_rotation(h.face, open->delta, h.joint_position[static_cast<int>(Joint::kJaw)],
                                         model_->landmarks.at("pogonion"), &miss, &motion);
  const Eigen::AngleAxisd turn(R);
  EXPECT_GT(motion, 15.0);
  EXPECT_LT(miss, 0.15 * motion);
  EXPECT_GT(std::abs(turn.axis().x()), 0.95);  // a hinge across the head
  EXPECT_GT(turn.angle(), 10 * M_PI / 180);
  EXPECT_LT(turn.angle(), 40 * M_PI / 180);
  EXPECT_LT((R * Vec3(0, -60, 80)).y(), -60) << "the chin goes down, not up";
}

TEST_F(ExpressionTest, ExpressionsCarryOntoASculptedFace) {
  // Onto the mean face itself the transfer gives the shapes back; onto a held-out subject's face
  // (the model has not seen it) they still close its lids and open its lips.
  auto same = expression_morphs(*model_, model_->mean_face);
  ASSERT_TRUE(same.ok()) << same.error();
  ASSERT_EQ(same->size(), model_->expressions.size());
  for (size_t e = 0; e < same->size(); ++e)
    EXPECT_LT(rms((*same)[e].delta, model_->expressions[e].delta), 0.01) << (*same)[e].name;

  const std::vector<Vec3>& face = corpus_->subjects.back().face;
  ASSERT_GT(rms(face, model_->mean_face), 2.0);
  auto carried = expression_morphs(*model_, face);
  ASSERT_TRUE(carried.ok()) << carried.error();
  auto get = [&](const std::string& n) {
    for (const FaceMorph& f : *carried)
      if (f.name == n) return f.delta;
    ADD_FAILURE() << n;
    return std::vector<Vec3>(face.size(), Vec3::Zero());
  };
  EXPECT_EQ((*carried)[0].unit, "weight");
  EXPECT_LT(eye_gap(*model_, plus(face, get("eyeBlink_L")), 0), 1.0);
  EXPECT_LT(eye_gap(*model_, plus(face, get("eyeBlink_R")), 1), 1.0);
  double least = 0, middle = 0;
  lip_heights(*model_, plus(face, get("jawOpen")), &least, &middle);
  EXPECT_GT(least, 0.0);
  EXPECT_GT(middle, 10.0);
  // Not a copy of the mean face's offsets: the shape follows the face it is on.
  EXPECT_GT(rms(get("jawOpen"), find(*model_, "jawOpen")->delta), 0.05);
}

}  // namespace
}  // namespace facesculpt
