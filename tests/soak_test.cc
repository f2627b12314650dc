// A random-edit soak of the sculpting core (docs/reliability.md#random-edit-soak;
// docs/design.md#edit-ops, #undo, #baking): seeded random sequences of ops through
// Editor::apply (drags whole and as gestures, 2D drags, global and regional sliders, bone modes,
// jaw moves, bakes, mode switches, symmetry, undo and redo, also during a gesture, random faces;
// a share absurd, past every bound or NaN, and a few in bounds but extreme) on the CPU reference
// solver and, for a few sequences, on the Vulkan backend, every op checked as it returns:
//   - the face, the parameters and the bones are finite;
//   - a solve did not raise its energy: energy_after <= energy_before (1 + 1e-6);
//   - a refused op changed nothing: face, parameters, bones, undo and redo depth, log, mode,
//     symmetry, gesture, and on Vulkan the face the device shows;
//   - undo and redo give back the faces they left, bit for bit; a bake or mode switch keeps
//     the face to 1e-4 mm and the bones exactly; symmetry changes nothing;
//   - few face triangles turn over against the mean face, and the bones stay under the skin
//     (a generalized winding number of the face at the bone vertices): bounds at what the
//     stand-in model does, measured (Sequence::kTurnedShare and after);
//   - on Vulkan, the device's face is the editor's to 1e-3 mm outside gestures;
// and at the end of each sequence undo back to the start gives the mean face bit for bit, and
// every third sequence its log replayed from a reset editor gives its face bit for bit
// (docs/design.md#formats).
//
// Every failure names the sequence's seed, the op's index and its JSON (NaN shows as null), and
// the line that runs that sequence alone (FACESCULPT_SOAK_TRACE=1 prints every op and figure):
//   FACESCULPT_SOAK_SEED=S FACESCULPT_SOAK_SEQUENCES=1 FACESCULPT_SOAK_VULKAN_SEQUENCES=0 build/tests/soak_tests
// The suite's short run: 30 CPU sequences of 25 ops, 3 on Vulkan. The long run:
//   FACESCULPT_SOAK_SEQUENCES=1000 FACESCULPT_SOAK_MINUTES=15 FACESCULPT_SOAK_VULKAN_SEQUENCES=30
//   build/tests/soak_tests
// (FACESCULPT_SOAK_OPS: ops per sequence; FACESCULPT_SOAK_MINUTES: no new sequence after that
// long, and it says so; FACESCULPT_SOAK_REPLAY_EVERY: replay every Nth sequence's log, 0 never.)
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "editor/editor.h"
#include "editor/session.h"
#include "eval/winding_number.h"
#include "model/model_io.h"
#include "solver/gauss_newton.h"
#include "solver_backend.h"
#if FACESCULPT_HAVE_VULKAN
#include "vulkan_solver.h"
#endif

namespace facesculpt {
namespace {

long env_long(const char* name, long fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::strtol(v, nullptr, 10) : fallback;
}

// ---------------------------------------------------------------------------------------------
// Geometry checks.

// Per triangle, the cosine between its normal on X and on the mean face: <= 0 is turned over.
struct TriangleFigure {
  double worst_cos = 1;
  int worst_triangle = -1;
  int turned = 0;   // cos <= 0 (a triangle with no area left counts as turned)
  double area = 0;  // theirs on the mean face, mm^2
};

TriangleFigure triangle_figure(const std::vector<Vec3>& X, const std::vector<Triangle>& T,
                               const std::vector<Vec3>& mean_normal, const std::vector<double>& mean_area,
                               std::vector<char>* ever_turned) {
  TriangleFigure f;
  for (size_t t = 0; t < T.size(); ++t) {
    const Vec3 n = (X[T[t].b] - X[T[t].a]).cross(X[T[t].c] - X[T[t].a]);
    const double len = n.norm();
    const double c = len > 1e-12 ? n.dot(mean_normal[t]) / len : -1;
    if (c <= 0) ++f.turned, f.area += mean_area[t], (*ever_turned)[t] = 1;
    if (c < f.worst_cos) f.worst_cos = c, f.worst_triangle = int(t);
  }
  return f;
}

bool all_finite(const std::vector<Vec3>& V) {
  for (const Vec3& v : V)
    if (!v.allFinite()) return false;
  return true;
}

bool all_finite(const std::vector<PatchParams>& P) {
  for (const PatchParams& q : P)
    if (!q.R.allFinite() || !q.t.allFinite() || !q.alpha.allFinite()) return false;
  return true;
}

bool same_params(const std::vector<PatchParams>& a, const std::vector<PatchParams>& b) {
  if (a.size() != b.size()) return false;
  for (size_t k = 0; k < a.size(); ++k)
    if (a[k].R != b[k].R || a[k].t != b[k].t || a[k].alpha != b[k].alpha) return false;
  return true;
}

double max_distance(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) d = std::max(d, (a[i] - b[i]).norm());
  return d;
}

// ---------------------------------------------------------------------------------------------
// What the soak shares between sequences: the model, its mean face's triangles and normals, the
// winding-number set-up and which bone vertices are inside on the mean face.

struct Shared {
  const Model* model = nullptr;
  std::vector<Triangle> triangles;
  std::vector<Vec3> mean_normal;  // unit, per triangle, on the mean face
  std::vector<Vec3> start_face;   // a fresh editor's face (the blend of the rest parameters)
  std::unique_ptr<WindingNumber> winding;
  std::array<std::vector<int>, 2> inside;    // per bone (skull, jaw): vertices with w > 1/2 on the mean
  std::array<std::vector<int>, 2> probes;    // of those, the ones checked after every op
  std::array<std::vector<double>, 2> depth;  // per bone vertex: its distance to the mean face's skin (mm)
  std::vector<double> mean_area;             // per triangle, on the mean face (mm^2)
  double face_area = 0;
  std::array<size_t, 2> bone_vertices = {0, 0};
  double fast_error = 0;                            // max |fast - exact| measured on the mean face
  std::vector<std::pair<int, int>> probes_checked;  // (bone, vertex) where it was measured
  Vec3 centre = Vec3::Zero();
  double reach = 0;  // the editor's bound: 3 head sizes from the centre
  std::vector<std::string> landmarks;
};

const Shared* g_shared = nullptr;
double shared_area(size_t k) { return g_shared->mean_area[k] / g_shared->face_area; }

// The whole run's figures, printed at the end (docs/reliability.md).
struct Stats {
  long sequences = 0, applied = 0, solved = 0, gesture_frames = 0;
  long refused_absurd = 0, refused_protocol = 0, refused_state = 0, extreme_accepted = 0, extreme_refused = 0;
  long unexpected = 0;  // failures of any kind (each also an ADD_FAILURE)
  long shape_checked = 0, ops_with_turned = 0, turned_total = 0;
  double worst_cos = 1;
  std::string worst_cos_at;
  double worst_probe_inside = 1;
  std::string worst_probe_at;
  int most_turned = 0;          // in one op
  double most_turned_area = 0;  // in one op, as a share of the face's area
  std::string most_area_at;
  std::string most_turned_at;
  std::vector<char> ever_turned;  // per triangle
  double deepest_out = 0;         // the mean-face depth of the deepest probe that left the skin (mm)
  std::string deepest_out_at;
  long probes_out = 0;  // probe checks outside, all ops
  std::map<std::string, std::array<int, 2>>
      newly;  // per op name and bone: probes newly outside, most in one op and all
  std::array<double, 2> worst_end_inside = {1, 1};
  std::string worst_end_at;
  long undo_backs = 0, replays = 0;
  double bake_worst = 0;  // a bake's or mode switch's move of the face, mm
  double undo_back_worst = 0;
  double device_host_worst = 0;           // Vulkan: the device's face against the editor's, mm
  double seconds = 0, apply_seconds = 0;  // all, and in Editor::apply
  std::map<std::string, long> refusals;   // by op name and kind
};

// One op to apply and what must come of it.
enum class Expect {
  kOk,       // a sane op: must succeed
  kAbsurd,   // out of every bound: must be refused by the checks
  kRefused,  // sane, but the editor's state refuses it (protocol, nothing to undo)
  kEither,   // in bounds but extreme: may succeed or fail, must stay finite and undo exactly
};

struct Step {
  EditOp op;
  Gesture gesture = Gesture::kWhole;
  Expect expect = Expect::kOk;
};

const char* gesture_name(Gesture g) {
  switch (g) {
    case Gesture::kWhole: return "whole";
    case Gesture::kBegin: return "begin";
    case Gesture::kMove: return "move";
    case Gesture::kEnd: return "end";
  }
  return "?";
}

// ---------------------------------------------------------------------------------------------
// One sequence: ops drawn from a seeded generator, each applied and checked.

class Sequence {
 public:
  Sequence(const Shared& s, Stats* stats, Editor* editor, uint64_t seed, Solver* device_solver, const char* backend)
      : s_(s),
        m_(*s.model),
        stats_(stats),
        e_(editor),
        seed_(seed),
        rng_(seed * 0x9E3779B97F4A7C15ull + 17),
        backend_(backend) {
#if FACESCULPT_HAVE_VULKAN
    device_ = dynamic_cast<VulkanSolver*>(device_solver);
#else
    (void)device_solver;
#endif
  }

  // False after the first failure (the rest of a sequence would only repeat it).
  bool run(int ops, bool replay_log) {
    for (index_ = 0; index_ < ops; ++index_)
      if (!apply_one(next())) return false;
    // End any gesture (undo cancels it), then check the whole bone sets once.
    if (e_->in_gesture() && !apply_one(Step{ops::Undo{}, Gesture::kWhole, Expect::kOk})) return false;
    if (!extreme_ && !check_all_bones()) return false;
    const std::vector<Vec3> face = e_->face();
    const std::vector<EditOp> log = e_->log();
    // Undo back to the start: every snapshot restored, the mean face exactly.
    const size_t depth = e_->undo_depth();
    for (size_t i = 0; i < depth; ++i) {
      ++index_;
      if (!apply_one(Step{ops::Undo{}, Gesture::kWhole, Expect::kOk})) return false;
    }
    ++stats_->undo_backs;
    const double off = max_distance(e_->face(), s_.start_face);
    stats_->undo_back_worst = std::max(stats_->undo_back_worst, off);
    if (e_->face() != s_.start_face || e_->undo_depth() != 0 || !same_params(e_->params(), rest_params(m_)) ||
        e_->bones().skull != rest_bones(m_).skull || e_->bones().jaw != rest_bones(m_).jaw)
      return failure("after " + std::to_string(depth) + " undos the editor is not back at the start: face " +
                     std::to_string(off) + " mm from the mean face");
    for (size_t k = 0; k < m_.patches.size(); ++k)
      if (e_->model().patches[k].mean != m_.patches[k].mean)
        return failure("after undoing back, patch " + std::to_string(k) + "'s mean is not the model's");
    for (size_t j = 0; j < m_.samples.size(); ++j)
      if (e_->model().samples[j].offset != Vec3::Zero())
        return failure("after undoing back, sample " + std::to_string(j) + " keeps a bake offset");
    // The log replayed from a reset editor: the same face, bit for bit.
    if (replay_log) {
      ++stats_->replays;
      if (auto st = e_->reset(seed_); !st) return failure("reset: " + st.error());
      if (auto st = replay(e_, log); !st) return failure("replaying the log: " + st.error());
      if (e_->face() != face)
        return failure("the log (" + std::to_string(log.size()) + " ops) replays to a face " +
                       std::to_string(max_distance(e_->face(), face)) + " mm from the sequence's");
    }
    return true;
  }

 private:
  template <class T>
  T uniform(T lo, T hi) {
    if constexpr (std::is_integral_v<T>) return std::uniform_int_distribution<T>(lo, hi)(rng_);
    else return std::uniform_real_distribution<T>(lo, hi)(rng_);
  }
  bool chance(double p) { return uniform(0.0, 1.0) < p; }
  Vec3 direction() {
    std::normal_distribution<double> g;
    Vec3 d(g(rng_), g(rng_), g(rng_));
    return d.norm() > 1e-9 ? d.normalized() : Vec3::UnitZ();
  }
  int vertex_count() const { return int(m_.mean_face.size()); }
  int random_vertex() { return uniform(0, vertex_count() - 1); }
  PointRef point(bool allow_near) {
    PointRef p;
    const double u = uniform(0.0, 1.0);
    if (u < 0.45) p.landmark = s_.landmarks[uniform<size_t>(0, s_.landmarks.size() - 1)];
    else if (u < 0.85 || !allow_near) p.vertex = random_vertex();
    else p.near = e_->face()[random_vertex()] + uniform(0.0, 3.0) * direction();
    return p;
  }
  int vertex_of(const PointRef& p) const {
    if (p.vertex) return *p.vertex;
    return m_.landmarks.at(*p.landmark);
  }
  const SemanticDirection& feature() { return m_.semantics[uniform<size_t>(0, m_.semantics.size() - 1)]; }
  void radii(double* inner, double* outer) {
    *inner = uniform(4.0, 25.0);
    *outer = *inner + uniform(8.0, 40.0);
  }
  View view() {
    View v;
    v.target = m_.mean_face[m_.landmarks.at("nose_tip")];
    Vec3 d = direction();
    d.z() = std::abs(d.z()) + 0.8;  // in front of the face
    v.eye = v.target + uniform(400.0, 800.0) * d.normalized();
    v.fov_deg = uniform(20.0, 40.0);
    return v;
  }

  // ---- the ops a user makes ----
  ops::Drag drag_op(bool gesture) {
    ops::Drag d;
    d.point = point(!gesture);
    radii(&d.inner, &d.outer);
    const Vec3 by = uniform(1.0, 12.0) * direction();
    if (chance(0.5)) d.by = by;
    else d.to = e_->face()[d.point.near ? 0 : vertex_of(d.point)] + by;
    if (d.point.near) d.to.reset(), d.by = by;
    return d;
  }
  ops::Drag2d drag2d_op() {
    ops::Drag2d d;
    d.point.vertex =
        chance(0.5) ? m_.landmarks.at(s_.landmarks[uniform<size_t>(0, s_.landmarks.size() - 1)]) : random_vertex();
    d.view = view();
    d.to_px = project_to_pixels(d.view, e_->face()[*d.point.vertex]) +
              Eigen::Vector2d(uniform(-15.0, 15.0), uniform(-15.0, 15.0));
    radii(&d.inner, &d.outer);
    return d;
  }
  ops::Semantic semantic_op(bool regional) {
    const SemanticDirection& f = feature();
    ops::Semantic s{f.name, uniform(-0.6, 0.6) * (f.hi - f.lo), std::nullopt};
    if (regional) {
      ops::SemanticRegion r;
      r.center = point(false);
      radii(&r.inner, &r.outer);
      s.region = r;
    }
    return s;
  }
  ops::Bone bone_op() {
    ops::Bone b;
    b.bone = uniform(0, 1);
    b.pc = uniform(0, int((b.bone == 0 ? m_.skull : m_.jaw).variance.size()) - 1);
    b.value = std::clamp(std::normal_distribution<double>(0, 1.2)(rng_), -3.0, 3.0);
    return b;
  }
  ops::BoneMove bone_move_op() {
    return ops::BoneMove{Vec3(uniform(-2.0, 2.0), uniform(-4.0, 2.0), uniform(-3.0, 4.0)),
                         Vec3(uniform(-4.0, 12.0), uniform(-3.0, 3.0), uniform(-3.0, 3.0))};
  }

  // ---- ops past every bound: refused by the checks (docs/design.md#edit-ops) ----
  EditOp absurd_op() {
    const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
    const Vec3 out = s_.centre + s_.reach * uniform(1.02, 20.0) * direction();  // past 3 head sizes
    ops::Drag d;
    d.point.vertex = random_vertex();
    d.to = e_->face()[*d.point.vertex] + Vec3(0, 0, 2);
    ops::Drag2d d2 = drag2d_op();
    ops::Semantic sem = semantic_op(false);
    const SemanticDirection* f = nullptr;
    for (const auto& x : m_.semantics)
      if (x.name == sem.feature) f = &x;
    ops::Bone b = bone_op();
    ops::BoneMove j = bone_move_op();
    switch (uniform(0, 33)) {
      case 0: d.point.vertex = -1; return d;
      case 1: d.point.vertex = vertex_count() + uniform(0, 1000); return d;
      case 2: d.point.vertex = std::numeric_limits<int>::min(); return d;
      case 3: d.to->y() = nan; return d;
      case 4: d.to->x() = -inf; return d;
      case 5: d.to = out; return d;
      case 6: d.to.reset(), d.by = s_.reach * uniform(1.02, 1e6) * direction(); return d;
      case 7: d.inner = 30, d.outer = uniform(0.0, 30.0); return d;
      case 8: d.outer = s_.reach * uniform(1.02, 100.0); return d;
      case 9: d.inner = chance(0.5) ? nan : -1.0; return d;
      case 10: d.point.vertex.reset(), d.point.landmark = "nose_tipp"; return d;
      case 11: d.point.vertex.reset(), d.point.near = Vec3(0, nan, 0); return d;
      case 12:
        if (chance(0.5)) d.by = Vec3(0, 0, 1);
        else d.to.reset();
        return d;  // both or neither
      case 13: d2.to_px.x() = nan; return d2;
      case 14: d2.to_px = Eigen::Vector2d(uniform(2.6, 1e6) * d2.view.width, 10); return d2;
      case 15: d2.view.width = uniform(-5, 0); return d2;
      case 16: d2.view.fov_deg = chance(0.5) ? 180.0 : nan; return d2;
      case 17: d2.view.eye = d2.view.target; return d2;
      case 18: d2.view.eye = out; return d2;
      case 19: d2.view.up = d2.view.target - d2.view.eye; return d2;
      case 20: sem.feature = "wisdom"; return sem;
      case 21: sem.value = chance(0.5) ? nan : inf; return sem;
      case 22: sem.value = (chance(0.5) ? 1 : -1) * uniform(3.05, 1e6) * (f->hi - f->lo); return sem;
      case 23: sem.region = ops::SemanticRegion{point(false), 10, s_.reach * 1.5}; return sem;
      case 24: sem.region = ops::SemanticRegion{PointRef{vertex_count(), {}, {}}, 10, 30}; return sem;
      case 25: b.bone = chance(0.5) ? 2 : -1; return b;
      case 26: b.pc = chance(0.5) ? -1 : int((b.bone == 0 ? m_.skull : m_.jaw).variance.size()); return b;
      case 27: b.value = chance(0.3) ? nan : (chance(0.5) ? 1 : -1) * uniform(5.05, 1e4); return b;
      case 28: j.translate = s_.reach * uniform(1.02, 1e3) * direction(); return j;
      case 29: j.translate.z() = nan; return j;
      case 30: j.rotate_deg[uniform(0, 2)] = (chance(0.5) ? 1 : -1) * uniform(180.5, 1e5); return j;
      case 31: return ops::Random{rng_(), chance(0.5) ? uniform(5.05, 1e4) : -1.0};
      case 32: return ops::Random{rng_(), chance(0.5) ? nan : inf};
      default: return ops::Mode{static_cast<EditMode>(uniform(3, 1000))};  // no such mode
    }
  }

  // ---- in bounds but at their edge: may be refused by the solve, must change nothing then ----
  EditOp extreme_op() {
    ops::Drag d;
    d.point.vertex = random_vertex();
    switch (uniform(0, 5)) {
      case 0: d.to = s_.centre + s_.reach * 0.97 * direction(); return d;
      case 1: d.to.reset(), d.by = s_.reach * 0.97 * direction(), d.outer = s_.reach * 0.97; return d;
      case 2: {
        const SemanticDirection& f = feature();
        return ops::Semantic{f.name, (chance(0.5) ? 2.95 : -2.95) * (f.hi - f.lo), std::nullopt};
      }
      case 3: {
        ops::Bone b = bone_op();
        b.value = chance(0.5) ? 4.95 : -4.95;
        return b;
      }
      case 4: return ops::BoneMove{Vec3(0, 0, 0), Vec3(uniform(-179.0, 179.0), uniform(-179.0, 179.0), 0)};
      default: return ops::Random{rng_(), 4.9};
    }
  }

  // The next step: the generator's choice, from what the editor is doing now.
  Step next() {
    const bool gesture = e_->in_gesture();
    if (!gesture) queue_.clear();  // its begin was refused, or an undo cancelled it
    if (undo_next_) {              // after an extreme op: back at once
      undo_next_ = false;
      return Step{ops::Undo{}, Gesture::kWhole, e_->undo_depth() > 0 ? Expect::kOk : Expect::kRefused};
    }
    if (gesture && !queue_.empty()) {
      const double u = uniform(0.0, 1.0);
      if (u < 0.05) return Step{ops::Undo{}, Gesture::kWhole, Expect::kOk};  // cancels it
      if (u < 0.09) {                                                        // the same gesture's move, absurd
        Step s = queue_.front();
        if (auto* d = std::get_if<ops::Drag>(&s.op)) {
          if (d->to) d->to = Vec3(std::numeric_limits<double>::quiet_NaN(), 0, 0);
          else d->by = s_.reach * 2 * direction();
        }
        if (auto* sem = std::get_if<ops::Semantic>(&s.op)) sem->value = 1e9;
        if (auto* b = std::get_if<ops::Bone>(&s.op)) b->value = std::numeric_limits<double>::infinity();
        if (auto* j = std::get_if<ops::BoneMove>(&s.op)) j->rotate_deg.x() = 720;
        if (auto* d2 = std::get_if<ops::Drag2d>(&s.op)) d2->to_px.y() = std::numeric_limits<double>::quiet_NaN();
        s.gesture = Gesture::kMove;
        s.expect = Expect::kAbsurd;
        return s;
      }
      if (u < 0.13) {  // anything else waits for the gesture's end
        Step s{ops::Bake{}, Gesture::kWhole, Expect::kRefused};
        if (chance(0.3)) s.op = ops::Redo{};
        else if (chance(0.4)) s.op = semantic_op(false), s.gesture = Gesture::kBegin;
        return s;
      }
      if (u < 0.16) {  // a move or end of another kind of gesture than the one under way
        const bool dragging = std::holds_alternative<ops::Drag>(queue_.front().op);
        return Step{dragging ? EditOp(bone_op()) : EditOp(drag_op(true)), chance(0.7) ? Gesture::kMove : Gesture::kEnd,
                    Expect::kRefused};
      }
      Step s = queue_.front();
      queue_.pop_front();
      return s;
    }
    if (gesture) return Step{ops::Undo{}, Gesture::kWhole, Expect::kOk};  // not ours: cancel it

    const double u = uniform(0.0, 1.0);
    if (u < 0.005) {  // a sane op with a Gesture that is none of the four (a binding's integer)
      return Step{drag_op(true), static_cast<Gesture>(uniform(4, 1000)), Expect::kAbsurd};
    }
    if (u < 0.14) {  // absurd values, whole or as a gesture's beginning
      const EditOp op = absurd_op();
      const bool can_gesture = op.index() >= 1 && op.index() <= 5;
      return Step{op, can_gesture && chance(0.3) ? Gesture::kBegin : Gesture::kWhole, Expect::kAbsurd};
    }
    if (u < 0.17) {  // a gesture's move or end with no gesture under way
      return Step{drag_op(true), chance(0.5) ? Gesture::kMove : Gesture::kEnd, Expect::kRefused};
    }
    if (u < 0.205) {
      undo_next_ = true;
      return Step{extreme_op(), Gesture::kWhole, Expect::kEither};
    }
    if (u < 0.30) return Step{drag_op(false)};
    if (u < 0.40) return begin_gesture(0);
    if (u < 0.45) {
      ops::Drag2d d = drag2d_op();
      if (chance(0.4)) return begin_gesture(1);
      return Step{d};  // mirrored with symmetry on (docs/design.md#symmetry)
    }
    if (u < 0.51) return Step{semantic_op(false)};
    if (u < 0.56) return Step{semantic_op(true)};
    if (u < 0.60) return begin_gesture(2);
    if (u < 0.64) return Step{bone_op()};
    if (u < 0.67) return begin_gesture(3);
    if (u < 0.71) return Step{bone_move_op()};
    if (u < 0.73) return begin_gesture(4);
    if (u < 0.76) return Step{ops::Bake{}};
    if (u < 0.79) return Step{ops::Mode{static_cast<EditMode>(uniform(0, 2))}};
    if (u < 0.815) return Step{ops::Symmetry{!e_->symmetry()}};
    if (u < 0.83) return Step{ops::BonesFollow{!e_->bones_follow()}};
    if (u < 0.91) return Step{ops::Undo{}, Gesture::kWhole, e_->undo_depth() > 0 ? Expect::kOk : Expect::kRefused};
    if (u < 0.96) return Step{ops::Redo{}, Gesture::kWhole, e_->redo_depth() > 0 ? Expect::kOk : Expect::kRefused};
    return Step{ops::Random{rng_(), uniform(0.2, 1.5)}};
  }

  // A gesture: its beginning now, 1 to 4 moves and the end queued. Moves keep the op's other
  // fields (point, radii, region, view) as a front end does; the values run towards the end's.
  Step begin_gesture(int kind) {
    const int moves = uniform(1, 4);
    std::vector<EditOp> frames;
    if (kind == 0) {
      ops::Drag end = drag_op(true);
      const Vec3 full = end.by ? *end.by : *end.to - e_->face()[vertex_of(end.point)];
      const Vec3 from = e_->face()[vertex_of(end.point)];
      for (int f = 0; f <= moves + 1; ++f) {
        ops::Drag d = end;
        const double a = double(f + 1) / (moves + 2);
        if (d.by) d.by = a * full;
        else d.to = from + a * full;
        frames.push_back(d);
      }
    } else if (kind == 1) {
      ops::Drag2d end = drag2d_op();
      const Eigen::Vector2d from = project_to_pixels(end.view, e_->face()[*end.point.vertex]);
      for (int f = 0; f <= moves + 1; ++f) {
        ops::Drag2d d = end;
        d.to_px = from + double(f + 1) / (moves + 2) * (end.to_px - from);
        frames.push_back(d);
      }
    } else if (kind == 2) {
      ops::Semantic end = semantic_op(chance(0.4));
      for (int f = 0; f <= moves + 1; ++f) {
        ops::Semantic s = end;
        s.value = double(f + 1) / (moves + 2) * end.value;
        frames.push_back(s);
      }
    } else if (kind == 3) {
      ops::Bone end = bone_op();
      for (int f = 0; f <= moves + 1; ++f)
        frames.push_back(ops::Bone{end.bone, end.pc, double(f + 1) / (moves + 2) * end.value});
    } else {
      ops::BoneMove end = bone_move_op();
      for (int f = 0; f <= moves + 1; ++f) {
        const double a = double(f + 1) / (moves + 2);
        frames.push_back(ops::BoneMove{a * end.translate, a * end.rotate_deg});
      }
    }
    for (size_t f = 1; f < frames.size(); ++f)
      queue_.push_back(Step{frames[f], f + 1 == frames.size() ? Gesture::kEnd : Gesture::kMove, Expect::kOk});
    return Step{frames[0], Gesture::kBegin, Expect::kOk};
  }

  // ---- applying and checking ----
  std::string describe(const Step& s) const {
    std::ostringstream o;
    o << edit_op_to_json(s.op).dump() << " (" << gesture_name(s.gesture);
    if (std::string(gesture_name(s.gesture)) == "?") o << " " << int(s.gesture);
    o << ")";
    if (auto* m = std::get_if<ops::Mode>(&s.op)) o << " [mode value " << int(m->mode) << "]";
    return o.str();
  }
  bool failure(const std::string& what) {
    ++stats_->unexpected;
    ADD_FAILURE() << backend_ << " sequence seed " << seed_ << ", op " << index_ << " "
                  << (last_ ? describe(*last_) : "") << ": " << what << "\n  replay: FACESCULPT_SOAK_SEED=" << seed_
                  << " FACESCULPT_SOAK_SEQUENCES=" << (device_ ? 0 : 1)
                  << " FACESCULPT_SOAK_VULKAN_SEQUENCES=" << (device_ ? 1 : 0) << " soak_tests";
    return false;
  }
  std::string where() const {
    return std::string(backend_) + " seed " + std::to_string(seed_) + " op " + std::to_string(index_) + " " +
           (last_ ? describe(*last_) : "");
  }

  struct Snapshot {
    std::vector<Vec3> face, device_face;
    std::vector<PatchParams> params;
    BoneState bones;
    size_t undo = 0, redo = 0, log = 0;
    bool gesture = false, symmetry = false;
    EditMode mode = EditMode::kDirect;
  };
  Snapshot snapshot() {
    Snapshot s{e_->face(),       {},
               e_->params(),     e_->bones(),
               e_->undo_depth(), e_->redo_depth(),
               e_->log().size(), e_->in_gesture(),
               e_->symmetry(),   e_->mode()};
#if FACESCULPT_HAVE_VULKAN
    if (device_) {
      auto f = device_->read_face();
      if (f) s.device_face = std::move(*f);
    }
#endif
    return s;
  }

  bool apply_one(const Step& step) {
    last_ = step;
    const Snapshot before = snapshot();
    const auto t0 = std::chrono::steady_clock::now();
    auto r = e_->apply(step.op, step.gesture);
    stats_->apply_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (trace_) {
      std::printf("  %s seed %llu op %d %s: %s", backend_, (unsigned long long)seed_, index_, describe(step).c_str(),
                  r ? (r->solved ? "solved" : "ok") : ("refused: " + r.error()).c_str());
      if (r && r->solved) std::printf(" E %.6g -> %.6g", r->energy_before, r->energy_after);
      std::printf("\n");
    }
    ++stats_->applied;
    if (step.gesture == Gesture::kBegin || step.gesture == Gesture::kMove) ++stats_->gesture_frames;
    const std::string name = edit_op_name(step.op);
    if (!r.ok()) {
      switch (step.expect) {
        case Expect::kOk: return failure("a sane op was refused: " + r.error());
        case Expect::kAbsurd: ++stats_->refused_absurd, ++stats_->refusals[name + " absurd"]; break;
        case Expect::kRefused:
          if (step.gesture != Gesture::kWhole || before.gesture)
            ++stats_->refused_protocol, ++stats_->refusals[name + " protocol"];
          else ++stats_->refused_state, ++stats_->refusals[name + " state"];
          break;
        case Expect::kEither:
          ++stats_->extreme_refused, ++stats_->refusals[name + " extreme"];
          undo_next_ = false;
          break;
      }
      return unchanged(before, r.error());
    }
    if (step.expect == Expect::kAbsurd) return failure("an absurd op was accepted");
    if (step.expect == Expect::kRefused) return failure("an op the editor's state forbids was accepted");
    if (step.expect == Expect::kEither) ++stats_->extreme_accepted;
    if (r->solved) ++stats_->solved;
    // Finite everywhere.
    if (!all_finite(e_->face()) || !all_finite(e_->params()) || !all_finite(e_->bones().skull) ||
        !all_finite(e_->bones().jaw))
      return failure("NaN or Inf in the face, the parameters or the bones");
    // A solve that went up is an error, never "solved" (docs/design.md#edit-ops).
    if (r->solved && !(r->energy_after <= r->energy_before * (1 + 1e-6)))
      return failure("the solve raised the energy: " + std::to_string(r->energy_before) + " -> " +
                     std::to_string(r->energy_after));
    if (!check_history(step, before)) return false;
    std::vector<Vec3> shown = e_->face();
#if FACESCULPT_HAVE_VULKAN
    if (device_) {
      const bool frame = e_->in_gesture();
      // The device's face: during a gesture the frames' (the editor's stays where it began),
      // otherwise what the editor holds, to float precision.
      auto f = device_->read_face();
      if (!f) return failure("reading the device's face: " + f.error());
      if (!all_finite(*f)) return failure("NaN or Inf in the device's face");
      if (frame) {
        shown = std::move(*f);
      } else {
        const double d = max_distance(*f, shown);
        stats_->device_host_worst = std::max(stats_->device_host_worst, d);
        if (d > kDeviceHostMm) return failure("the device shows a face " + std::to_string(d) + " mm from the editor's");
      }
    }
#endif
    if (!extreme_) return check_shape(shown);
    return true;
  }

  // Undo and redo give back the face they left, bit for bit (docs/design.md#undo), an undo
  // during a gesture the face from before it began; a bake or a mode switch keeps the face to
  // 1e-4 mm (docs/design.md#baking) and the bones exactly; symmetry changes nothing.
  bool check_history(const Step& step, const Snapshot& b) {
    const std::vector<Vec3> now = e_->face();
    const bool undo = std::holds_alternative<ops::Undo>(step.op), redo = std::holds_alternative<ops::Redo>(step.op);
    if (undo || redo) {
      std::vector<Past>& from = undo ? undo_past_ : redo_past_;
      if (from.empty()) return failure("the test's history is empty where the editor's is not");
      const bool cancel = undo && b.gesture;
      if (now != from.back().face)
        return failure(std::string(cancel ? "cancelling the gesture"
                                   : undo ? "undo"
                                          : "redo") +
                       " gave a face " + std::to_string(max_distance(now, from.back().face)) +
                       " mm from the one it left");
      const bool was_extreme = from.back().extreme;
      from.pop_back();
      if (cancel) redo_past_ = std::move(redo_at_begin_);
      else (undo ? redo_past_ : undo_past_).push_back({b.face, extreme_});
      extreme_ = was_extreme;
    } else if (e_->undo_depth() == b.undo + 1) {
      undo_past_.push_back({b.face, extreme_});
      if (step.gesture == Gesture::kBegin) redo_at_begin_ = std::move(redo_past_);
      redo_past_.clear();
      extreme_ = extreme_ || step.expect == Expect::kEither;
    }
    if (undo_past_.size() != e_->undo_depth() || redo_past_.size() != e_->redo_depth())
      return failure("undo/redo depth " + std::to_string(e_->undo_depth()) + "/" + std::to_string(e_->redo_depth()) +
                     " where the ops applied make " + std::to_string(undo_past_.size()) + "/" +
                     std::to_string(redo_past_.size()));
    const bool bones_same = e_->bones().skull == b.bones.skull && e_->bones().jaw == b.bones.jaw;
    if (std::holds_alternative<ops::Bake>(step.op) || std::holds_alternative<ops::Mode>(step.op)) {
      const double d = max_distance(now, b.face);
      stats_->bake_worst = std::max(stats_->bake_worst, d);
      if (d > 1e-4 || !bones_same)
        return failure("the bake moved the face " + std::to_string(d) + " mm" + (bones_same ? "" : " and the bones"));
    }
    if ((std::holds_alternative<ops::Symmetry>(step.op) || std::holds_alternative<ops::BonesFollow>(step.op)) &&
        (now != b.face || !bones_same || !same_params(e_->params(), b.params)))
      return failure(std::string("turning ") + edit_op_name(step.op) + " on or off changed the face");
    return true;
  }

  // A refused op changed nothing.
  bool unchanged(const Snapshot& b, const std::string& error) {
    const Snapshot a = snapshot();
    std::string what;
    if (a.face != b.face) what += " face (" + std::to_string(max_distance(a.face, b.face)) + " mm)";
    if (!same_params(a.params, b.params)) what += " parameters";
    if (a.bones.skull != b.bones.skull || a.bones.jaw != b.bones.jaw) what += " bones";
    if (a.undo != b.undo || a.redo != b.redo) what += " undo/redo depth";
    if (a.log != b.log) what += " log";
    if (a.gesture != b.gesture) what += " gesture";
    if (a.symmetry != b.symmetry || a.mode != b.mode) what += " mode/symmetry";
    if (a.device_face != b.device_face)
      what += " device face (" + std::to_string(max_distance(a.device_face, b.device_face)) + " mm)";
    if (what.empty()) return true;
    return failure("refused (" + error + ") but changed:" + what);
  }

  // No triangle turned over, and the bones' probes are still under the skin.
  bool check_shape(const std::vector<Vec3>& X) {
    ++stats_->shape_checked;
    stats_->ever_turned.resize(s_.triangles.size(), 0);
    const TriangleFigure t = triangle_figure(X, s_.triangles, s_.mean_normal, s_.mean_area, &stats_->ever_turned);
    const double turned_share = double(t.turned) / s_.triangles.size(), area = t.area / s_.face_area;
    if (trace_) {
      std::printf("    triangles: worst cos %.4f (triangle %d), %d turned", t.worst_cos, t.worst_triangle, t.turned);
      // Where: the landmark nearest each turned triangle on the mean face, and their area.
      std::map<std::string, std::pair<int, double>> near;
      for (size_t k = 0; k < s_.triangles.size(); ++k) {
        const Triangle& q = s_.triangles[k];
        if ((X[q.b] - X[q.a]).cross(X[q.c] - X[q.a]).dot(s_.mean_normal[k]) > 0) continue;
        std::string best;
        double d = 1e300;
        for (const auto& [name, v] : m_.landmarks)
          if ((m_.mean_face[v] - m_.mean_face[q.a]).norm() < d)
            d = (m_.mean_face[v] - m_.mean_face[q.a]).norm(), best = name;
        near[best].first++, near[best].second += s_.mean_area[k];
      }
      for (const auto& [name, n] : near) std::printf(" %s %d (%.1f mm^2)", name.c_str(), n.first, n.second);
      std::printf("\n");
    }
    if (t.worst_cos < stats_->worst_cos) stats_->worst_cos = t.worst_cos, stats_->worst_cos_at = where();
    if (t.turned > 0) ++stats_->ops_with_turned, stats_->turned_total += t.turned;
    if (t.turned > stats_->most_turned) stats_->most_turned = t.turned, stats_->most_turned_at = where();
    if (area > stats_->most_turned_area) stats_->most_turned_area = area, stats_->most_area_at = where();
    if (turned_share > kTurnedShare || area > kTurnedArea)
      return failure(std::to_string(t.turned) + " triangles turned over (cos <= 0 against the mean face), " +
                     std::to_string(area) + " of the face's area; the worst " + std::to_string(t.worst_triangle) +
                     " at cos " + std::to_string(t.worst_cos));
    winding_.set_face(X);
    const BoneState& b = e_->bones();
    for (int bone = 0; bone < 2; ++bone) {
      const std::vector<Vec3>& V = bone == 0 ? b.skull : b.jaw;
      int in = 0;
      int newly = 0;
      for (int v : s_.probes[bone]) {
        const bool inside = winding_.fast(V[v]) > 0.5;
        in += inside;
        const long key = bone * 100000 + v;
        if (!inside && !out_now_.count(key)) ++newly;
        if (!inside) out_now_.insert(key);
        else out_now_.erase(key);
        if (!inside) {
          ++stats_->probes_out;
          if (s_.depth[bone][v] > stats_->deepest_out)
            stats_->deepest_out = s_.depth[bone][v], stats_->deepest_out_at = where();
        }
      }
      const double share = double(in) / std::max<size_t>(1, s_.probes[bone].size());
      if (trace_) std::printf("    %s probes inside %.4f\n", bone == 0 ? "skull" : "jaw", share);
      if (share < stats_->worst_probe_inside) stats_->worst_probe_inside = share, stats_->worst_probe_at = where();
      auto& nb = stats_->newly[std::string(edit_op_name(last_->op)) + (bone ? " jaw" : " skull")];
      nb[0] = std::max(nb[0], newly);
      nb[1] += newly;
      if (newly > 0 && trace_) std::printf("    %d newly out\n", newly);
      if (share < kProbesInside)
        return failure(std::string(bone == 0 ? "skull" : "jaw") + ": " + std::to_string(s_.probes[bone].size() - in) +
                       " of " + std::to_string(s_.probes[bone].size()) + " probe vertices left the skin");
    }
    return true;
  }

  // Every bone vertex inside on the mean face, at the sequence's end.
  bool check_all_bones() {
    const std::vector<Vec3> X = e_->face();
    winding_.set_face(X);
    for (int bone = 0; bone < 2; ++bone) {
      const std::vector<Vec3>& V = bone == 0 ? e_->bones().skull : e_->bones().jaw;
      int in = 0;
      for (int v : s_.inside[bone]) in += winding_.fast(V[v]) > 0.5;
      const double share = double(in) / std::max<size_t>(1, s_.inside[bone].size());
      if (share < stats_->worst_end_inside[bone])
        stats_->worst_end_inside[bone] = share,
        stats_->worst_end_at = std::string(backend_) + " seed " + std::to_string(seed_);
      if (share < kAllInside[bone])
        return failure(std::string(bone == 0 ? "skull" : "jaw") + ": at the end " +
                       std::to_string(s_.inside[bone].size() - in) + " of " + std::to_string(s_.inside[bone].size()) +
                       " vertices inside on the mean face are outside");
    }
    return true;
  }

 public:
  // The bounds (docs/reliability.md#random-edit-soak has the measured figures they sit below):
  // what the stand-in model does, measured by the long run (1,000 CPU sequences and 20 Vulkan
  // ones, 2026-12-25, the bone points left to the bone), with a margin. They are not zero:
  // - triangles turn over after about 1 op in 7, in the folds at the corners of the eyes and
  //   the mouth, 1.7e-4 of all triangle checks on the CPU and 5.7e-4 on Vulkan; the most in
  //   one op 103 triangles (1.4%, a random face at 1.37 of the corpus' spread), the most area
  //   0.4% of the face's (a drag of an outer eye corner);
  // - the bones leave the skin: drags push the skin through the bone where they release E_A
  //   (docs/design.md#region; a chin's menton dragged 11.7 mm up left 39% of the jaw's probes
  //   inside after the op), a jaw opened by 10 degrees and lowered 4 mm takes the jaw's probes
  //   out (the corpus' faces are all closed-mouthed, so no patch mode opens a mouth); at the
  //   sequences' ends at worst 97.4% of the skull's inside vertices and 83.5% of the jaw's
  //   were still inside (88% and 80% with the bone-point subspace).
  static constexpr double kTurnedShare = 0.03;           // of the triangles, after one op (measured 0.014)
  static constexpr double kTurnedArea = 0.02;            // of the face's area, after one op (measured 0.004)
  static constexpr double kProbesInside = 0.30;          // of the probes, after one op (measured 0.39)
  static constexpr double kAllInside[2] = {0.95, 0.75};  // skull, jaw at a sequence's end (0.974, 0.835)
  static constexpr double kDeviceHostMm = 1e-3;

 private:
  const Shared& s_;
  const Model& m_;
  Stats* stats_;
  Editor* e_;
  uint64_t seed_;
  std::mt19937_64 rng_;
  const char* backend_;
#if FACESCULPT_HAVE_VULKAN
  VulkanSolver* device_ = nullptr;
#else
  void* device_ = nullptr;
#endif
  std::deque<Step> queue_;
  bool undo_next_ = false;
  int index_ = 0;
  std::optional<Step> last_;
  std::set<long> out_now_;
  // The states the editor's undo and redo stacks must give back (their faces, and whether they
  // come from an extreme op, whose shape is not checked: undone at once, a redo brings it
  // back), and the redo stack a gesture put aside when it began (its cancel brings it back).
  struct Past {
    std::vector<Vec3> face;
    bool extreme = false;
  };
  std::vector<Past> undo_past_, redo_past_, redo_at_begin_;
  bool extreme_ = false;  // the state now
  bool trace_ = env_long("FACESCULPT_SOAK_TRACE", 0) != 0;
  WindingNumber winding_ = *s_.winding;
};

// ---------------------------------------------------------------------------------------------

class SoakTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto m = load_model(TEST_MODEL);
    ASSERT_TRUE(m.ok()) << m.error();
    model_ = new Model(std::move(*m));
    shared_ = new Shared;
    Shared& s = *shared_;
    s.model = model_;
    s.triangles = triangulate(model_->faces);
    for (const Triangle& t : s.triangles) {
      const auto& X = model_->mean_face;
      const Vec3 n = (X[t.b] - X[t.a]).cross(X[t.c] - X[t.a]);
      s.mean_normal.push_back(n.normalized());
      s.mean_area.push_back(0.5 * n.norm());
      s.face_area += 0.5 * n.norm();
    }
    Editor fresh(*model_, 1);
    s.start_face = fresh.face();
    for (const auto& [name, v] : model_->landmarks) s.landmarks.push_back(name);
    Vec3 lo, hi;
    bounds(model_->mean_face, &lo, &hi);
    s.centre = 0.5 * (lo + hi);
    s.reach = 3 * (hi - lo).norm();
    s.winding = std::make_unique<WindingNumber>(s.start_face, s.triangles);
    // Which bone vertices the mean face covers: where it is open (the neck, the skull's back
    // beyond the crop) they are outside from the start and the check does not apply.
    const BoneState rest = rest_bones(*model_);
    std::mt19937_64 rng(5);
    for (int bone = 0; bone < 2; ++bone) {
      const std::vector<Vec3>& V = bone == 0 ? rest.skull : rest.jaw;
      s.bone_vertices[bone] = V.size();
      s.depth[bone].assign(V.size(), 0);
      std::vector<std::pair<double, int>> depth;  // distance to the nearest skin vertex
      for (size_t v = 0; v < V.size(); ++v) {
        double d = std::numeric_limits<double>::infinity();
        for (const Vec3& x : s.start_face) d = std::min(d, (x - V[v]).squaredNorm());
        s.depth[bone][v] = std::sqrt(d);
        if (s.winding->fast(V[v]) <= 0.5) continue;
        s.inside[bone].push_back(int(v));
        depth.push_back({std::sqrt(d), int(v)});
      }
      // The probes checked after every op: the vertices nearest the skin (thin skin: the brow,
      // the nose's bridge, the chin), where a bone would break through first, and a few others.
      std::sort(depth.begin(), depth.end());
      for (size_t i = 0; i < depth.size(); ++i)
        if (i < kNearProbes || std::uniform_int_distribution<size_t>(0, depth.size())(rng) < kOtherProbes)
          s.probes[bone].push_back(depth[i].second);
      // The fast sum against the exact one, at the probes and at other inside vertices.
      for (size_t i = 0; i < depth.size(); i += std::max<size_t>(1, depth.size() / 100))
        s.probes_checked.push_back({bone, depth[i].second});
      for (int v : s.probes[bone]) s.probes_checked.push_back({bone, v});
      for (size_t i = 0; i < 40; ++i)
        s.probes_checked.push_back({bone, std::uniform_int_distribution<int>(0, int(V.size()) - 1)(rng)});
    }
    for (int bone = 0; bone < 2; ++bone)
      std::printf("soak: %s probes %zu, depth %.2f .. %.2f mm\n", bone ? "jaw" : "skull", s.probes[bone].size(),
                  s.depth[bone][s.probes[bone].front()], s.depth[bone][s.probes[bone].back()]);
    g_shared = shared_;
    for (const auto& [bone, v] : s.probes_checked) {
      const Vec3& x = (bone == 0 ? rest.skull : rest.jaw)[v];
      s.fast_error = std::max(s.fast_error, std::abs(s.winding->fast(x) - s.winding->exact(x)));
    }
  }
  static constexpr size_t kNearProbes = 96, kOtherProbes = 32;
  static constexpr double kTurnedOverall =
      2e-3;  // of all triangle checks in a run (measured 1.7e-4 cpu, 5.7e-4 vulkan)
  // The fixture's face closes over the whole head but the neck: every bone vertex is inside.
  static constexpr double kMinSkullCovered = 0.99, kMinJawCovered = 0.99;
  static void TearDownTestSuite() {
    delete shared_;
    delete model_;
  }
  static Model* model_;
  static Shared* shared_;
};
Model* SoakTest::model_ = nullptr;
Shared* SoakTest::shared_ = nullptr;

// The mean face covers the bones it should, and the fast winding number is the exact one.
TEST_F(SoakTest, TheMeanFaceCoversTheBonesAndTheFastWindingNumberIsExact) {
  const Shared& s = *shared_;
  const double skull = double(s.inside[0].size()) / s.bone_vertices[0],
               jaw = double(s.inside[1].size()) / s.bone_vertices[1];
  {
    const auto t0 = std::chrono::steady_clock::now();
    double sum = 0;
    const BoneState rest = rest_bones(*model_);
    for (int v : s.inside[0]) sum += s.winding->fast(rest.skull[v]);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("soak: fast winding %.1f us per point (%g)\n", 1e6 * sec / s.inside[0].size(), sum);
  }
  std::printf("soak: mean face: %zu triangles, %.0f mm^2 (median triangle %.2f mm^2)\n", s.triangles.size(),
              s.face_area, [&] {
                auto a = s.mean_area;
                std::nth_element(a.begin(), a.begin() + a.size() / 2, a.end());
                return a[a.size() / 2];
              }());
  std::printf(
      "soak: mean face: %zu of %zu skull vertices inside (%.3f), %zu of %zu jaw (%.3f); %zu clusters; "
      "fast against exact at %zu points: max %.2e\n",
      s.inside[0].size(), s.bone_vertices[0], skull, s.inside[1].size(), s.bone_vertices[1], jaw, s.winding->clusters(),
      s.probes_checked.size(), s.fast_error);
  EXPECT_LT(s.fast_error, 2e-2);
  EXPECT_GT(skull, kMinSkullCovered);
  EXPECT_GT(jaw, kMinJawCovered);
  // A point far outside winds 0 and the head's middle 1.
  EXPECT_LT(std::abs(s.winding->exact(s.centre + Vec3(0, 0, 2000))), 1e-3);
  EXPECT_GT(s.winding->exact(s.centre), 0.5);
}

void print(const char* backend, const Stats& st) {
  const double T = double(g_shared->triangles.size());
  std::printf(
      "soak %s: %ld sequences, %ld ops applied (%ld gesture frames), %ld solved; refused: %ld absurd, "
      "%ld gesture protocol, %ld by state (nothing to undo/redo); extreme in-bounds "
      "ops: %ld accepted, %ld refused; failures %ld\n",
      backend, st.sequences, st.applied, st.gesture_frames, st.solved, st.refused_absurd, st.refused_protocol,
      st.refused_state, st.extreme_accepted, st.extreme_refused, st.unexpected);
  double ever = 0;
  long n_ever = 0;
  for (size_t k = 0; k < st.ever_turned.size(); ++k)
    if (st.ever_turned[k]) ever += shared_area(k), ++n_ever;
  std::printf(
      "soak %s: triangles after %ld ops: worst cos against the mean face %.4f (%s); %ld ops turned one or "
      "more (cos <= 0), %.2e of all triangle checks; the most in one op %d (%.2e of the triangles; %s), "
      "the most area %.2e of the face's (%s); %ld triangles ever turned, %.2e of the face's area\n",
      backend, st.shape_checked, st.worst_cos, st.worst_cos_at.c_str(), st.ops_with_turned,
      st.turned_total / std::max(1.0, T * st.shape_checked), st.most_turned, st.most_turned / T,
      st.most_turned_at.c_str(), st.most_turned_area, st.most_area_at.c_str(), n_ever, ever);
  std::printf(
      "soak %s: bones: worst share of the probes inside after an op %.4f (%s); %ld probe checks outside, "
      "the deepest on the mean face that left %.2f mm (%s); at the sequences' ends, worst share of the "
      "mean face's inside vertices still inside: skull %.4f, jaw %.4f (%s)\n",
      backend, st.worst_probe_inside, st.worst_probe_at.c_str(), st.probes_out, st.deepest_out,
      st.deepest_out_at.c_str(), st.worst_end_inside[0], st.worst_end_inside[1], st.worst_end_at.c_str());
  std::printf("soak %s: probes newly outside after one op (most in one op / all):", backend);
  for (const auto& [k, b] : st.newly)
    if (b[1] > 0) std::printf(" %s %d/%d;", k.c_str(), b[0], b[1]);
  std::printf("\n");
  std::printf(
      "soak %s: %ld undos back to the start (worst %.3g mm from the mean face), %ld logs replayed; bakes "
      "moved the face up to %.3g mm; device against editor face: worst %.3g mm; %.1f s (%.1f s in apply), "
      "%.1f ms per op\n",
      backend, st.undo_backs, st.undo_back_worst, st.replays, st.bake_worst, st.device_host_worst, st.seconds,
      st.apply_seconds, 1e3 * st.seconds / std::max<long>(1, st.applied));
  std::printf("soak %s: refusals:", backend);
  for (const auto& [k, n] : st.refusals) std::printf(" %s %ld;", k.c_str(), n);
  std::printf("\n");
}

// Runs `count` sequences from `first` on `editor` (reset to each sequence's seed).
Stats soak(const Shared& s, Editor* editor, Solver* solver, const char* backend, long first, long count, int ops,
           int replay_every) {
  Stats st;
  const double minutes = double(env_long("FACESCULPT_SOAK_MINUTES", 0));
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  for (long i = 0; i < count; ++i) {
    if (minutes > 0 && elapsed() > 60 * minutes) {
      std::printf("soak %s: stopped after %.1f min (FACESCULPT_SOAK_MINUTES): %ld of %ld sequences\n", backend,
                  elapsed() / 60, i, count);
      break;
    }
    const uint64_t seed = uint64_t(first + i);
    if (auto st0 = editor->reset(seed); !st0) {
      ADD_FAILURE() << "reset: " << st0.error();
      break;
    }
    Sequence seq(s, &st, editor, seed, solver, backend);
    const double area0 = st.most_turned_area;
    const int turned0 = st.most_turned;
    seq.run(ops, replay_every > 0 && i % replay_every == 0);
    if (env_long("FACESCULPT_SOAK_PER_SEQUENCE", 0))
      std::printf("soak %s: seed %llu%s%s\n", backend, (unsigned long long)seed,
                  st.most_turned_area > area0 ? (" most area " + std::to_string(st.most_turned_area)).c_str() : "",
                  st.most_turned > turned0 ? (" most turned " + std::to_string(st.most_turned)).c_str() : "");
    ++st.sequences;
    if (st.unexpected >= 5) {
      ADD_FAILURE() << "soak " << backend << ": stopping after " << st.unexpected << " failures";
      break;
    }
  }
  st.seconds = elapsed();
  print(backend, st);
  return st;
}

TEST_F(SoakTest, RandomEditSequencesOnTheCpu) {
  const long n = env_long("FACESCULPT_SOAK_SEQUENCES", 30);
  if (n <= 0) GTEST_SKIP() << "FACESCULPT_SOAK_SEQUENCES=0";
  GaussNewtonSolver cpu;
  Editor editor(*model_, 1);
  editor.set_solver(&cpu);
  const Stats st = soak(*shared_, &editor, &cpu, "cpu", env_long("FACESCULPT_SOAK_SEED", 1), n,
                        int(env_long("FACESCULPT_SOAK_OPS", 25)), int(env_long("FACESCULPT_SOAK_REPLAY_EVERY", 3)));
  EXPECT_EQ(st.unexpected, 0);
  EXPECT_GT(st.solved, 0);
  EXPECT_GT(st.refused_absurd, 0);
  // Turned triangles stay a tiny share of all the checks (1.0e-3 in the long run).
  EXPECT_LT(st.turned_total / (double(shared_->triangles.size()) * std::max(1L, st.shape_checked)), kTurnedOverall);
}

#if FACESCULPT_HAVE_VULKAN
TEST_F(SoakTest, RandomEditSequencesOnVulkan) {
  const long n = env_long("FACESCULPT_SOAK_VULKAN_SEQUENCES", 3);
  if (n <= 0) GTEST_SKIP() << "FACESCULPT_SOAK_VULKAN_SEQUENCES=0";
  Editor editor(*model_, 1);
  auto backend = make_solver_backend(editor.model(), "vulkan", "", /*validation=*/true);
  ASSERT_TRUE(backend.ok()) << backend.error();
  ASSERT_NE(backend->vulkan, nullptr) << backend->fallback_note;
  VulkanSolver* vs = backend->vulkan;
  editor.set_solver(vs);
  // Seeds of their own (1,000,001 on), so the CPU run's sequences are not repeated.
  const Stats st = soak(*shared_, &editor, vs, "vulkan", env_long("FACESCULPT_SOAK_SEED", 1000001), n,
                        int(env_long("FACESCULPT_SOAK_OPS", 25)), int(env_long("FACESCULPT_SOAK_REPLAY_EVERY", 3)));
  EXPECT_EQ(st.unexpected, 0);
  EXPECT_GT(st.solved, 0);
  EXPECT_LT(st.turned_total / (double(shared_->triangles.size()) * std::max(1L, st.shape_checked)), kTurnedOverall);
  EXPECT_EQ(backend->context->validation_messages(), 0) << backend->context->last_validation_message();
}
#endif

}  // namespace
}  // namespace facesculpt

namespace facesculpt {
namespace {

// Regression tests for what the soak found (docs/reliability.md#random-edit-soak).

// A Mode or a Gesture made from an integer that is none of its values (a binding's) was
// accepted: a mode "?" went into the log, and the session written from it could not be read
// back; an op with such a gesture was applied and given an undo step but never logged.
TEST_F(SoakTest, AModeOrGestureOutsideItsValuesIsRefused) {
  GaussNewtonSolver cpu;
  Editor editor(*model_, 1);
  editor.set_solver(&cpu);
  const auto face = editor.face();
  auto mode = editor.apply(ops::Mode{static_cast<EditMode>(7)});
  ASSERT_FALSE(mode.ok());
  EXPECT_EQ(mode.error(), "mode: unknown mode 7 (direct, semantic, anatomical)");
  EXPECT_FALSE(validate_edit_op(ops::Mode{static_cast<EditMode>(-1)}, *model_, "op 0").ok());
  ops::Drag drag;
  drag.point.landmark = "nose_tip";
  drag.by = Vec3(0, 0, 4);
  auto gesture = editor.apply(drag, static_cast<Gesture>(4));
  ASSERT_FALSE(gesture.ok());
  EXPECT_EQ(gesture.error(), "drag: gesture 4 is none of whole, begin, move, end");
  EXPECT_EQ(editor.face(), face);
  EXPECT_EQ(editor.undo_depth(), 0u);
  EXPECT_TRUE(editor.log().empty());
  EXPECT_EQ(editor.mode(), EditMode::kDirect);
  // Every mode there is still switches.
  for (const EditMode m : {EditMode::kSemantic, EditMode::kAnatomical, EditMode::kDirect})
    EXPECT_TRUE(editor.apply(ops::Mode{m}).ok()) << mode_name(m);
}

// A gesture's end is the op logged; one whose radii or region differed from the beginning's
// was accepted, and the session replayed it with the end's region to another face (1.46 mm
// here: a nose drag begun at 15/40 mm, ended at 5/20).
TEST_F(SoakTest, AGesturesMovesKeepItsRegion) {
  GaussNewtonSolver cpu;
  Editor editor(*model_, 1);
  editor.set_solver(&cpu);
  ops::Drag d;
  d.point.landmark = "nose_tip";
  d.by = Vec3(0, 0, 3);
  ASSERT_TRUE(editor.apply(d, Gesture::kBegin).ok());
  ops::Drag narrower = d;
  narrower.by = Vec3(0, 0, 6);
  narrower.inner = 5;
  narrower.outer = 20;
  for (const Gesture g : {Gesture::kMove, Gesture::kEnd}) {
    auto r = editor.apply(narrower, g);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error(), "drag: the region changed during the gesture (keep its radii and region)");
    EXPECT_TRUE(editor.in_gesture());
  }
  d.by = Vec3(0, 0, 6);
  ASSERT_TRUE(editor.apply(d, Gesture::kEnd).ok());
  // A slider's region likewise; a global slider has none to change.
  ops::Semantic local{"bmi", 2, ops::SemanticRegion{PointRef{{}, std::string("pogonion"), {}}, 15, 35}};
  ASSERT_TRUE(editor.apply(local, Gesture::kBegin).ok());
  ops::Semantic global = local;
  global.region.reset();
  EXPECT_FALSE(editor.apply(global, Gesture::kMove).ok());
  local.value = 4;
  ASSERT_TRUE(editor.apply(local, Gesture::kEnd).ok());
  Editor again(*model_, 1);
  again.set_solver(&cpu);
  ASSERT_TRUE(replay(&again, editor.log()).ok());
  EXPECT_TRUE(again.face() == editor.face()) << max_distance(again.face(), editor.face()) << " mm apart";
}

#if FACESCULPT_HAVE_VULKAN
// A move that does not continue the gesture under way was refused after the state had been
// snapshot, and putting it back put the gesture's beginning on the device: the face it shows
// (the studio draws it) jumped back from the last frame by the whole drag (8.1 mm in the soak,
// 7.3 mm here), until the next move.
TEST_F(SoakTest, ARefusedMoveLeavesTheDevicesFaceWhereTheGestureIs) {
  Editor editor(*model_, 1);
  auto backend = make_solver_backend(editor.model(), "vulkan", "", /*validation=*/true);
  ASSERT_TRUE(backend.ok()) << backend.error();
  ASSERT_NE(backend->vulkan, nullptr) << backend->fallback_note;
  VulkanSolver* vs = backend->vulkan;
  editor.set_solver(vs);
  const int nose = model_->landmarks.at("nose_tip");
  ops::Drag drag;
  drag.point.vertex = nose;
  drag.by = Vec3(0, 0, 3);
  ASSERT_TRUE(editor.apply(drag, Gesture::kBegin).ok());
  drag.by = Vec3(0, 0, 8);
  ASSERT_TRUE(editor.apply(drag, Gesture::kMove).ok());
  auto shown = vs->read_face();
  ASSERT_TRUE(shown.ok()) << shown.error();
  ASSERT_GT(((*shown)[nose] - model_->mean_face[nose]).norm(), 4.0);  // the frame's face, not the editor's
  ops::Drag other = drag;
  other.point.vertex = nose + 1;
  View view;
  view.target = model_->mean_face[nose];
  ops::Drag2d moved_view{PointRef{nose, {}, {}}, view, Eigen::Vector2d(400, 400), 15, 40};
  for (const auto& [op, g] :
       {std::pair{EditOp(ops::Bone{0, 0, 1.0}), Gesture::kMove}, std::pair{EditOp(other), Gesture::kMove},
        std::pair{EditOp(ops::Semantic{"age", 5, std::nullopt}), Gesture::kEnd},
        std::pair{EditOp(moved_view), Gesture::kMove}}) {
    auto r = editor.apply(op, g);
    ASSERT_FALSE(r.ok()) << edit_op_to_json(op).dump();
    EXPECT_NE(r.error().find("no gesture"), std::string::npos) << r.error();
    auto now = vs->read_face();
    ASSERT_TRUE(now.ok());
    EXPECT_TRUE(*now == *shown) << r.error() << ": the device's face moved by " << max_distance(*now, *shown) << " mm";
    EXPECT_TRUE(editor.in_gesture());
  }
  // And the gesture goes on from its last frame to its end.
  drag.by = Vec3(0, 0, 10);
  ASSERT_TRUE(editor.apply(drag, Gesture::kEnd).ok());
  EXPECT_GT((editor.face()[nose] - model_->mean_face[nose]).norm(), 5.0);
}
#endif

}  // namespace
}  // namespace facesculpt
