#include "editor/editor.h"

#include <chrono>
#include <cmath>
#include <random>

#include "model/bone_frame.h"
#include "model/mirror.h"

namespace facesculpt {
namespace {

const std::string kMirrorSuffix = "#mirror";  // a slider entry made by symmetry

// The feature a slider entry is for ("age#mirror" -> "age").
std::string feature_of(const std::string& key) { return key.substr(0, key.find('#')); }

Eigen::Matrix3d rotation_deg(const Vec3& r) {
  const double k = M_PI / 180;
  return (Eigen::AngleAxisd(r.z() * k, Vec3::UnitZ()) * Eigen::AngleAxisd(r.y() * k, Vec3::UnitY()) *
          Eigen::AngleAxisd(r.x() * k, Vec3::UnitX()))
      .toRotationMatrix();
}

OpReport unsolved(const std::string& op) {
  OpReport r;
  r.op = op;
  return r;
}

// A gesture's key: what its moves must continue. Empty for ops that cannot be gestures.
std::string gesture_key(const EditOp& op, int vertex) {
  if (std::holds_alternative<ops::Drag>(op)) return "drag:" + std::to_string(vertex);
  if (std::holds_alternative<ops::Drag2d>(op)) return "drag2d:" + std::to_string(vertex);
  if (auto* s = std::get_if<ops::Semantic>(&op)) return "semantic:" + s->feature;
  if (auto* b = std::get_if<ops::Bone>(&op)) return "bone:" + std::to_string(b->bone) + ":" + std::to_string(b->pc);
  if (std::holds_alternative<ops::BoneMove>(op)) return "bone_move";
  return "";
}

// Whether a gesture's move keeps the region its beginning set: a drag's or 2D drag's radii, a
// slider's region. The end is the op logged, and a session replays it whole with its own
// region, so one that changed mid-gesture would replay to another face.
bool same_region(const EditOp& a, const EditOp& b) {
  auto same_point = [](const PointRef& p, const PointRef& q) {
    return p.vertex == q.vertex && p.landmark == q.landmark && p.near == q.near;
  };
  if (auto* x = std::get_if<ops::Drag>(&a)) {
    auto* y = std::get_if<ops::Drag>(&b);
    return y && x->inner == y->inner && x->outer == y->outer;
  }
  if (auto* x = std::get_if<ops::Drag2d>(&a)) {
    auto* y = std::get_if<ops::Drag2d>(&b);
    return y && x->inner == y->inner && x->outer == y->outer;
  }
  if (auto* x = std::get_if<ops::Semantic>(&a)) {
    auto* y = std::get_if<ops::Semantic>(&b);
    if (!y || x->region.has_value() != y->region.has_value()) return false;
    return !x->region || (x->region->inner == y->region->inner && x->region->outer == y->region->outer &&
                          same_point(x->region->center, y->region->center));
  }
  return true;
}

}  // namespace

Editor::Editor(Model model, uint64_t seed, EditorOptions options)
    : model_(std::move(model)), options_(options), seed_(seed) {
  for (const Patch& p : model_.patches) state_.means.push_back(p.mean);
  state_.offsets.assign(model_.samples.size(), Vec3::Zero());
  state_.baked_bones = rest_bones(model_);
  state_.bones = state_.baked_bones;
  state_.jaw_pivot = model_.jaw.pivot;
  state_.baked_face = model_.mean_face;
  state_.params = rest_params(model_);
  state_.skull_pc = Eigen::VectorXd::Zero(model_.skull.variance.size());
  state_.jaw_pc = Eigen::VectorXd::Zero(model_.jaw.variance.size());
  initial_ = state_;
}

double Editor::slider(const std::string& feature) const {
  auto it = state_.sliders.find(feature);
  return it == state_.sliders.end() ? 0.0 : it->second.first;
}

double Editor::bone_coefficient(int bone, int pc) const {
  const Eigen::VectorXd& c = bone == 0 ? state_.skull_pc : state_.jaw_pc;
  return pc >= 0 && pc < c.size() ? c[pc] : 0.0;
}

Status Editor::reset(uint64_t seed) {
  gesture_.clear();
  gesture_redo_.clear();
  undo_.clear();
  redo_.clear();
  log_.clear();
  seed_ = seed;
  draws_ = 0;
  return restore(initial_);
}

Model Editor::initial_model() const {
  Model m = model_;
  for (size_t k = 0; k < m.patches.size(); ++k) m.patches[k].mean = initial_.means[k];
  for (size_t j = 0; j < m.samples.size(); ++j) m.samples[j].offset = initial_.offsets[j];
  return m;
}

// Puts a snapshot back: the model's baked means and offsets too, so that the face is exact;
// a backend that keeps the parameters gets them back and shows their face.
Status Editor::restore(State s) {
  state_ = std::move(s);
  for (size_t k = 0; k < model_.patches.size(); ++k) model_.patches[k].mean = state_.means[k];
  for (size_t j = 0; j < model_.samples.size(); ++j) model_.samples[j].offset = state_.offsets[j];
  if (!solver_) return Ok{};
  Status st = solver_->model_changed(model_);
  if (st && solver_->keeps_params()) st = solver_->keep(state_.params);
  return on_cpu_if_device_failed(st);
}

// Whether a failed call failed on the solver's device (not on its request); if so the CPU
// reference takes over, and it needs nothing handed over (the state is the host's).
template <class R>
bool Editor::falls_back(const R& r) {
  if (r || r.kind() != ErrorKind::kDevice || solver_ == &cpu_) return false;
  use_cpu(r.error());
  return true;
}

// Such a failure of a backend call is no failure for the editor.
Status Editor::on_cpu_if_device_failed(Status st) { return falls_back(st) ? Status(Ok{}) : st; }

Editor::MoveState Editor::move_state() const {
  return {state_.drags,      state_.projections, state_.sliders,
          state_.skull_pc,   state_.jaw_pc,      state_.jaw_translate,
          state_.jaw_rotate, state_.bones,       kept_ ? std::vector<PatchParams>() : state_.params};
}

// A failed frame: what the move set goes back; the kept parameters go back to where the
// gesture began (the frames before it are not kept apart), on the host they are as before.
Status Editor::restore_move(MoveState m) {
  state_.drags = std::move(m.drags);
  state_.projections = std::move(m.projections);
  state_.sliders = std::move(m.sliders);
  state_.skull_pc = std::move(m.skull_pc);
  state_.jaw_pc = std::move(m.jaw_pc);
  state_.jaw_translate = m.jaw_translate;
  state_.jaw_rotate = m.jaw_rotate;
  state_.bones = std::move(m.bones);
  if (kept_)
    if (auto st = on_cpu_if_device_failed(solver_->keep(state_.params)); !st || kept_) return st;
  if (!m.params.empty()) state_.params = std::move(m.params);  // empty: kept by a device since lost
  return Ok{};
}

void Editor::use_cpu(const std::string& why) {
  solver_ = &cpu_;
  kept_ = false;  // what the device kept is gone; params() hold where the gesture began
  backend_note_ = "the solver's device failed (" + why + "); the editor goes on on the CPU reference";
}

// The one entry point. Whatever fails puts back the state, the random draws and the gesture
// as they were: no undo step, no log entry, no change.
Result<OpReport> Editor::apply(const EditOp& op, Gesture gesture) {
  const std::string name = edit_op_name(op);
  if (pending_) return fail(name + ": a solve is in flight (poll it first)");
  done_.reset();
  // A Gesture made from an integer (a binding's) can be none of the four: such an op would be
  // applied and given an undo step but never logged, so its session would not replay it.
  if (gesture != Gesture::kWhole && gesture != Gesture::kBegin && gesture != Gesture::kMove && gesture != Gesture::kEnd)
    return fail(name + ": gesture " + std::to_string(int(gesture)) + " is none of whole, begin, move, end");
  if (auto st = validate_edit_op(op, model_, ""); !st) return st;
  const bool whole = gesture == Gesture::kWhole;
  if (!whole && gesture_key(op, 0).empty()) return fail(name + ": is not a gesture (apply it whole)");
  const bool is_undo = std::holds_alternative<ops::Undo>(op), is_redo = std::holds_alternative<ops::Redo>(op);
  if (!gesture_.empty()) {
    // During a gesture: undo cancels it (it was never logged, so neither is the undo); any
    // other op but the gesture's own moves waits for its end, so the log replays exactly.
    if (is_undo) return cancel_gesture();
    if (gesture == Gesture::kWhole || gesture == Gesture::kBegin)
      return fail(name + ": a gesture (" + gesture_ + ") is under way; end it first");
  }
  if (is_undo || is_redo) {
    auto r = is_undo ? undo() : redo();
    if (r) log_.push_back(op);
    return r;
  }
  const bool continues = gesture == Gesture::kMove || gesture == Gesture::kEnd;
  const int vertex = point_of(op);
  // A move or end that does not continue the gesture under way is refused before anything is
  // set: putting the state back would also put the gesture's beginning back on a backend that
  // keeps the parameters, and the face it shows would jump back from the last frame.
  if (continues)
    if (auto st = check_continues(op, vertex); !st) return st;
  // A gesture's frames change only what a move sets (copying the whole state each frame
  // would cost more than the frame's solve at the paper's scale); other ops snapshot it all.
  std::optional<State> before;
  std::optional<MoveState> move_before;
  if (gesture == Gesture::kMove) move_before = move_state();
  else before = state_;
  const uint64_t draws = draws_;
  const std::string gesture_before = gesture_;
  const Vec3 origin_before = gesture_origin_;
  solve_iterations_ =
      gesture == Gesture::kBegin || gesture == Gesture::kMove ? options_.gesture_iterations : options_.iterations;
  gesture_phase_ = gesture;
  Result<OpReport> r = continues ? continue_gesture(op, vertex, solve_iterations_) : dispatch(op, vertex);
  gesture_phase_ = Gesture::kWhole;
  if (!r) {
    // A failed device, not a bad op: the state goes back on the CPU, and the op runs there.
    const bool device = falls_back(r);
    const Status st = before ? restore(std::move(*before)) : restore_move(std::move(*move_before));
    if (!st) return fail(r.error() + "; and restoring: " + st.error());
    draws_ = draws;
    gesture_ = gesture_before;
    gesture_origin_ = origin_before;
    if (device) return apply(op, gesture);
    return r;
  }
  // A mode op that changes nothing is no undo step (it is logged: the session is every op).
  const auto* mode = std::get_if<ops::Mode>(&op);
  if (!continues && !(mode && before->mode == state_.mode)) {
    undo_.push_back(std::move(*before));
    if (gesture == Gesture::kBegin) {  // back if the gesture is cancelled
      gesture_redo_ = std::move(redo_);
      gesture_draws_ = draws;
    }
    redo_.clear();
  }
  if (gesture == Gesture::kEnd) gesture_redo_.clear();
  gesture_ = gesture == Gesture::kBegin ? gesture_key(op, vertex) : gesture == Gesture::kMove ? gesture_ : "";
  if (gesture == Gesture::kBegin) gesture_op_ = op;
  if (gesture == Gesture::kWhole || gesture == Gesture::kEnd) log_.push_back(op);
  return r;
}

int Editor::point_of(const EditOp& op) const {
  return std::visit(
      [&](const auto& o) -> int {
        if constexpr (requires { o.point; }) return resolve(o.point);
        return -1;
      },
      op);
}

int Editor::resolve(const PointRef& p) const {
  if (p.vertex) return *p.vertex;
  if (p.landmark) return model_.landmarks.at(*p.landmark);
  const auto X = face();
  int best = 0;
  for (size_t v = 1; v < X.size(); ++v)
    if ((X[v] - *p.near).squaredNorm() < (X[best] - *p.near).squaredNorm()) best = int(v);
  return best;
}

Result<OpReport> Editor::dispatch(const EditOp& op, int vertex) {
  gesture_.clear();
  if (auto* o = std::get_if<ops::Mode>(&op)) return set_mode(o->mode);
  if (auto* o = std::get_if<ops::Drag>(&op)) {
    gesture_origin_ = face()[vertex];
    return drag(vertex, o->to ? *o->to : gesture_origin_ + *o->by, o->inner, o->outer);
  }
  if (auto* o = std::get_if<ops::Drag2d>(&op)) return drag2d(vertex, o->view, o->to_px, o->inner, o->outer);
  if (auto* o = std::get_if<ops::Semantic>(&op)) {
    std::optional<Region> region;
    if (o->region) region = Region{face()[resolve(o->region->center)], o->region->inner, o->region->outer};
    return semantic(o->feature, o->value, region);
  }
  if (auto* o = std::get_if<ops::Bone>(&op)) return bone_pc(o->bone, o->pc, o->value);
  if (auto* o = std::get_if<ops::BoneMove>(&op)) return move_jaw(o->translate, o->rotate_deg);
  if (std::holds_alternative<ops::Bake>(op)) return bake();
  if (auto* o = std::get_if<ops::Symmetry>(&op)) return set_symmetry(o->on);
  if (auto* o = std::get_if<ops::BonesFollow>(&op)) return set_bones_follow(o->on);
  if (auto* o = std::get_if<ops::Random>(&op)) return random_face(o->seed, o->scale);
  return fail(std::string(edit_op_name(op)) + ": not handled");
}

Result<OpReport> Editor::continue_gesture(const EditOp& op, int vertex, int iterations) {
  if (auto st = set_move(op, vertex); !st) return st;
  return solve(edit_op_name(op), iterations);
}

// Whether a move or end continues the gesture under way (same key; a 2D drag in the same view).
Status Editor::check_continues(const EditOp& op, int vertex) const {
  const std::string name = edit_op_name(op), key = gesture_key(op, vertex);
  if (gesture_.empty() || key != gesture_)
    return fail(name + ": no gesture " + (key.empty() ? name : key) + " to continue" +
                (gesture_.empty() ? "" : " (the gesture under way is " + gesture_ + ")"));
  if (auto* o = std::get_if<ops::Drag2d>(&op); o && !view_projection(o->view).isApprox(state_.view_projection))
    return fail("drag2d: the view changed during the gesture");
  if (!same_region(op, gesture_op_))
    return fail(name + ": the region changed during the gesture (keep its radii and region)");
  return Ok{};
}

// A move's new values for the constraints its gesture began (no solve; check_continues first).
Status Editor::set_move(const EditOp& op, int vertex) {
  if (auto* o = std::get_if<ops::Drag>(&op)) {
    const Vec3 target = o->to ? *o->to : gesture_origin_ + *o->by;
    const int m = drag_partner(vertex);
    for (PositionTarget& t : state_.drags) {
      if (t.vertex == vertex) t.target = target;
      if (m != vertex && t.vertex == m) t.target = reflected(target);
    }
  } else if (auto* o = std::get_if<ops::Drag2d>(&op)) {
    const int m = drag_partner(vertex);
    for (ProjectionTarget& t : state_.projections)
      if (t.vertex == vertex || (t.vertex == m && t.mirrored)) t.target = pixels_to_ndc(o->view, o->to_px);
  } else if (auto* o = std::get_if<ops::Semantic>(&op)) {
    state_.sliders[o->feature].first = o->value;
    auto m = state_.sliders.find(o->feature + kMirrorSuffix);
    if (m != state_.sliders.end()) m->second.first = o->value;
    update_bones();
  } else if (auto* o = std::get_if<ops::Bone>(&op)) {
    (o->bone == 0 ? state_.skull_pc : state_.jaw_pc)[o->pc] = o->value;
    update_bones();
  } else if (auto* o = std::get_if<ops::BoneMove>(&op)) {
    state_.jaw_translate = o->translate;
    state_.jaw_rotate = o->rotate_deg;
    update_bones();
  }
  return Ok{};
}

Status Editor::submit(const EditOp& op) {
  const std::string name = edit_op_name(op);
  if (pending_) return fail(name + ": a solve is in flight (poll it first)");
  if (!solver_ || !solver_->keeps_params() || !kept_ || gesture_.empty())
    return fail(name +
                ": submit is for the moves of a gesture begun on a backend that keeps the parameters (apply it)");
  if (auto st = validate_edit_op(op, model_, ""); !st) return st;
  const int vertex = point_of(op);
  if (auto st = check_continues(op, vertex); !st) return st;  // before anything is set (see apply)
  done_.reset();
  MoveState before = move_state();
  const uint64_t draws = draws_;
  auto undo = [&](const Status& why) -> Status {
    if (auto st = restore_move(std::move(before)); !st) return fail(why.error() + "; and restoring: " + st.error());
    draws_ = draws;
    return Ok{};
  };
  if (auto st = set_move(op, vertex); !st) {
    if (auto back = undo(st); !back) return back;
    return st;
  }
  SolveOptions opt;
  opt.max_iterations = options_.gesture_iterations;
  opt.pcg_tolerance = options_.gesture_pcg_tolerance;
  if (auto st = solver_->submit_kept(state_.bones, constraints(), opt); !st) {
    const bool device = falls_back(st);
    if (auto back = undo(st); !back) return back;
    if (!device) return st.error_with(name + ": ");
    // The move again on the CPU, blocking: the host's next poll finds it done.
    auto r = apply(op, Gesture::kMove);
    if (!r) return r;
    done_ = std::move(*r);
    return Ok{};
  }
  pending_ = Pending{std::move(before), op, name, std::chrono::steady_clock::now()};
  return Ok{};
}

Result<std::optional<OpReport>> Editor::poll(bool wait) {
  if (!pending_) {
    std::optional<OpReport> done = std::move(done_);  // a move submit() solved on the CPU
    done_.reset();
    return done;
  }
  auto rep = solver_->poll_kept(wait);
  if (rep && !*rep) return std::optional<OpReport>();  // the device still works
  Pending p = std::move(*pending_);
  pending_.reset();
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - p.t0).count();
  Result<OpReport> r = rep ? checked_report(p.name, **rep, ms) : Result<OpReport>(rep.error_with(p.name + ": "));
  if (!r) {  // as apply() does with a failed move, and on a failed device the move again on the CPU
    const bool device = falls_back(r);
    if (auto st = restore_move(std::move(p.before)); !st) return fail(r.error() + "; and restoring: " + st.error());
    if (!device) return r;
    auto again = apply(p.op, Gesture::kMove);
    if (!again) return again;
    return std::optional<OpReport>(std::move(*again));
  }
  return std::optional<OpReport>(std::move(*r));
}

ConstraintSet Editor::constraints() const {
  ConstraintSet c;
  c.weights = mode_weights(state_.mode);
  c.positions = state_.drags;
  c.positions.insert(c.positions.end(), state_.holds.begin(), state_.holds.end());
  c.projections = state_.projections;
  c.view_projection = state_.view_projection;
  c.anatomy_scale = state_.anatomy_scale;
  if (state_.mode == EditMode::kSemantic) {
    // Targets: the baked face plus the sliders' differentials at the random 5% (and, for a
    // local slider, every vertex of its region), the rest of those vertices held.
    std::mt19937_64 rng(seed_ ^ 0x5e3a);
    std::uniform_real_distribution<double> u(0, 1);
    const auto& X = state_.baked_face;
    struct Active {
      const SemanticDirection* direction;
      double value;
      const std::optional<Region>* region;
    };
    std::vector<Active> active;
    for (const auto& [name, slider] : state_.sliders)
      for (const SemanticDirection& s : model_.semantics)
        if (s.name == feature_of(name)) active.push_back({&s, slider.first, &slider.second});
    for (size_t v = 0; v < X.size(); ++v) {
      const bool sampled = u(rng) < options_.hold_fraction;
      Vec3 d = Vec3::Zero();
      bool in_region = false;
      for (const Active& a : active) {
        const double w = *a.region ? region_weight(**a.region, X[v]) : 1.0;
        in_region |= a.region->has_value() && w > 0;
        d += a.value * w * a.direction->face[v];
      }
      if (sampled || in_region) c.positions.push_back({static_cast<int>(v), X[v] + d, 1.0});
    }
  }
  return c;
}

// Bones: the baked ones and the global semantic sliders (the base shapes), the jaw's pose;
// update_bones adds the PCA sliders and poses them (posed_bones).
BonePose Editor::bone_pose() const {
  BonePose p{state_.baked_bones.skull, state_.baked_bones.jaw, rotation_deg(state_.jaw_rotate), state_.jaw_pivot,
             state_.jaw_translate};
  for (const auto& [name, slider] : state_.sliders) {
    if (slider.second) continue;  // a local edit leaves the bones
    for (const SemanticDirection& s : model_.semantics)
      if (s.name == feature_of(name)) {
        for (size_t v = 0; v < p.skull_base.size(); ++v) p.skull_base[v] += slider.first * s.skull[v];
        for (size_t v = 0; v < p.jaw_base.size(); ++v) p.jaw_base[v] += slider.first * s.jaw[v];
      }
  }
  return p;
}

void Editor::update_bones() { state_.bones = posed_bones(model_, bone_pose(), state_.skull_pc, state_.jaw_pc); }

Result<OpReport> Editor::solve(const std::string& op, int max_iterations) {
  OpReport r;
  r.op = op;
  if (!solver_) return fail(op + ": no solver");
  const ConstraintSet c = constraints();
  if (c.positions.empty() && c.projections.empty() && state_.mode != EditMode::kAnatomical) {
    r.solved = false;  // nothing to solve for (a fresh mode)
    return r;
  }
  // A gesture ends with the solve its logged op replays: from where the gesture began, so
  // that a session reproduces the face bit for bit; it begins from here too.
  if (gesture_phase_ == Gesture::kBegin) gesture_params_ = state_.params;
  if (gesture_phase_ == Gesture::kEnd) state_.params = gesture_params_;
  // A gesture's frames on a backend that keeps the parameters (docs/design.md#vulkan) stay
  // there: each warm-starts from the last, nothing comes back but the report, and params()
  // stay where the gesture began until its end solves as above (one upload, one read).
  const bool frame = gesture_phase_ == Gesture::kBegin || gesture_phase_ == Gesture::kMove;
  const bool kept = frame && solver_->keeps_params();
  if (kept && gesture_phase_ == Gesture::kBegin)
    if (auto st = solver_->keep(state_.params); !st) return st.error_with(op + ": ");
  const auto t0 = std::chrono::steady_clock::now();
  SolveOptions opt;
  opt.max_iterations = max_iterations;
  if (frame) opt.pcg_tolerance = options_.gesture_pcg_tolerance;
  auto rep =
      kept ? solver_->solve_kept(state_.bones, c, opt) : solver_->solve(model_, state_.bones, c, &state_.params, opt);
  r.solve_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  kept_ = kept;
  if (!rep) return rep.error_with(op + ": ");
  auto checked = checked_report(op, *rep, r.solve_ms);
  if (!checked || frame || state_.mode != EditMode::kDirect || !state_.bones_follow) return checked;
  if (auto st = follow_with_bones(c, opt, &*checked); !st) return st.error_with(op + ": ");
  return checked;
}

// The bones follow the skin (docs/design.md#bone-inference): as unknowns of the skin's solve
// (kJointRounds linearization), on the editor's CPU reference where the backend keeps the
// bones fixed (Ceres; a Vulkan solver of a model with more bone coefficients than its kernels
// take), so that every backend infers the same bones. Each solve is checked as the op's own.
Status Editor::follow_with_bones(const ConstraintSet& c, const SolveOptions& opt, OpReport* r) {
  BoneFitOptions fo;
  fo.anatomy = c.weights.anatomy;  // at full weight where a drag released E_A: the skin moved there
  Solver* solver = solver_->solves_bones() ? solver_ : &cpu_;
  bool first = true;
  auto solve = [&](const BoneState& bones, const ConstraintSet& with) -> Result<SolveReport> {
    state_.bones = bones;
    const auto t0 = std::chrono::steady_clock::now();
    auto rep = solver->solve(model_, state_.bones, with, &state_.params, opt);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!rep) return rep;
    auto again = checked_report(r->op, *rep, ms);
    if (!again) return again;
    // The op's energy is then the joint one: the skin's E plus the terms the bones' fit adds
    // (E_A at full weight where a drag released it, the prior on the coefficients). The op's
    // start is reported as the skin solve's start plus those terms where the first round
    // began (its start less the skin solve's end: the same parameters and bones), so that
    // energy_after <= energy_before holds for the op as for each of its solves:
    // E_joint(end) <= E_skin(skin end) + extra(skin end) <= E_skin(start) + extra(skin end).
    if (first) r->energy_before += again->energy_before - r->energy_after;
    first = false;
    r->solve_ms += ms;
    r->gn_iterations += again->gn_iterations;
    r->pcg_iterations += again->pcg_iterations;
    r->h2d_bytes += again->h2d_bytes;
    r->d2h_bytes += again->d2h_bytes;
    r->energy_after = again->energy_after;
    return rep;
  };
  auto bones = solve_with_bones(model_, bone_pose(), c, fo, kJointRounds, &state_.skull_pc, &state_.jaw_pc, solve);
  if (!bones) return bones;
  state_.bones = std::move(*bones);
  return Ok{};
}

// No silent failure: a solve that overflowed, or ended above where it started (every accepted
// step lowers E, docs/design.md#levenberg), is an error and the op is undone. (Kept parameters
// that overflowed show in the energy, which the device computes from them.)
Result<OpReport> Editor::checked_report(const std::string& op, const SolveReport& rep, double ms) const {
  bool finite = std::isfinite(rep.initial_energy) && std::isfinite(rep.final_energy);
  for (const PatchParams& q : state_.params)
    finite = finite && q.R.allFinite() && q.t.allFinite() && q.alpha.allFinite();
  if (!finite) return fail(op + ": the solve diverged (the energy or the parameters are not finite)");
  if (rep.final_energy > rep.initial_energy * (1 + 1e-6) + 1e-12)
    return fail(op + ": the solve raised the energy (" + std::to_string(rep.initial_energy) + " -> " +
                std::to_string(rep.final_energy) + ")");
  OpReport r;
  r.op = op;
  r.solve_ms = ms;
  r.h2d_bytes = rep.h2d_bytes;
  r.d2h_bytes = rep.d2h_bytes;
  r.solved = true;
  r.gn_iterations = rep.gn_iterations;
  r.pcg_iterations = rep.pcg_iterations;
  r.energy_before = rep.initial_energy;
  r.energy_after = rep.final_energy;
  return r;
}

// docs/design.md#region. A symmetric drag's two regions are one pair (docs/design.md#symmetry):
// two regions built apart would each put holds in the other's free zone (its random 5% and, if
// they overlap, its falloff band), holding one side back. With mirror == vertex every step
// below is the single region's, bit for bit (the same draw, holds and release).
void Editor::add_drag_region(int vertex, int mirror, double inner, double outer, const std::vector<Vec3>& X) {
  // The new region replaces older holds inside it (inside either region of a pair).
  const Vec3 c = X[vertex], cm = X[mirror];
  std::vector<PositionTarget> kept;
  for (const PositionTarget& t : state_.holds)
    if ((X[t.vertex] - c).norm() >= outer && (X[t.vertex] - cm).norm() >= outer) kept.push_back(t);
  state_.holds = std::move(kept);
  // One draw per region or pair: a replay draws the same holds from seed_ + the same count.
  const uint64_t seed = seed_ + ++draws_;
  std::vector<PositionTarget> holds;
  if (mirror == vertex) {
    auto targets = drag_targets(X, vertex, X[vertex], inner, outer, options_.hold_fraction, seed);
    holds.assign(targets.begin() + 1, targets.end());
  } else {
    holds = pair_drag_holds(X, vertex, mirror, model_.mirror, inner, outer, options_.hold_fraction, seed);
  }
  // Inside the region the user overrides the anatomy: E_A fades out towards the centre (it
  // would otherwise hold the skin at the corpus' thickness against the drag); for a pair,
  // s_j <- min(s_j, 1 - max(w, w_mirror)).
  const Region region{c, inner, outer}, other{cm, inner, outer};
  if (state_.anatomy_scale.empty()) state_.anatomy_scale.assign(model_.samples.size(), 1.0);
  for (size_t j = 0; j < model_.samples.size(); ++j) {
    const Vec3& x = X[model_.samples[j].vertex];
    const double w = std::max(region_weight(region, x), region_weight(other, x));
    state_.anatomy_scale[j] = std::min(state_.anatomy_scale[j], 1 - w);
  }
  state_.holds.insert(state_.holds.end(), holds.begin(), holds.end());
}

int Editor::drag_partner(int vertex) const {
  if (!state_.symmetry || model_.mirror.empty()) return vertex;
  return model_.mirror[vertex];  // a midplane vertex is its own: dragged once
}

Result<OpReport> Editor::drag(int vertex, const Vec3& target, double inner, double outer) {
  if (!target.allFinite()) return fail("drag: the target must be finite");
  if (auto st = ensure_mode(EditMode::kDirect); !st) return st;
  const auto X = face();
  std::vector<std::pair<int, Vec3>> edits = {{vertex, target}};
  const int m = drag_partner(vertex);
  if (m != vertex) edits.push_back({m, reflected(target)});
  add_drag_region(vertex, m, inner, outer, X);
  for (const auto& [v, p] : edits) {
    const int u = v;  // clang 14 cannot capture a structured binding
    std::erase_if(state_.drags, [u](const PositionTarget& t) { return t.vertex == u; });
    std::erase_if(state_.holds, [u](const PositionTarget& t) { return t.vertex == u; });
    state_.drags.push_back({v, p, options_.handle_weight});
  }
  return solve("drag", solve_iterations_);
}

// With symmetry on, the mirror vertex m gets the same pixel as a mirrored target: its mirror
// image's projection is pulled there (ProjectionTarget::mirrored), so m moves as the mirror
// image of the clicked side, in the same view (docs/design.md#symmetry).
Result<OpReport> Editor::drag2d(int vertex, const View& view, const Eigen::Vector2d& px, double inner, double outer) {
  if (auto st = ensure_mode(EditMode::kDirect); !st) return st;
  const auto X = face();
  const Eigen::Matrix4d vp = view_projection(view);
  if (!state_.projections.empty() && !vp.isApprox(state_.view_projection)) {
    for (const ProjectionTarget& t : state_.projections) state_.drags.push_back({t.vertex, X[t.vertex], 1.0});
    state_.projections.clear();
  }
  state_.view_projection = vp;
  const int m = drag_partner(vertex);
  add_drag_region(vertex, m, inner, outer, X);
  // The residual in NDC is 2 / width of a pixel: weigh it in pixels (about a millimetre at
  // arm's length), as a handle.
  const double half = 0.5 * std::max(view.width, view.height);
  const Eigen::Vector2d q = pixels_to_ndc(view, px);
  for (int v : m != vertex ? std::vector<int>{vertex, m} : std::vector<int>{vertex}) {
    std::erase_if(state_.projections, [&](const ProjectionTarget& t) { return t.vertex == v; });
    std::erase_if(state_.drags, [&](const PositionTarget& t) { return t.vertex == v; });
    state_.projections.push_back({v, q, options_.handle_weight * half * half, v != vertex});
  }
  return solve("drag2d", solve_iterations_);
}

Result<OpReport> Editor::semantic(const std::string& feature, double value, const std::optional<Region>& region) {
  if (auto st = ensure_mode(EditMode::kSemantic); !st) return st;
  state_.sliders[feature] = {value, region};
  state_.sliders.erase(feature + kMirrorSuffix);
  if (state_.symmetry && region && std::abs(region->center.x()) > 1e-6) {
    Region m = *region;  // the mirrored region, as a second entry of the same feature
    m.center = reflected(m.center);
    state_.sliders[feature + kMirrorSuffix] = {value, m};
  }
  update_bones();
  return solve("semantic", solve_iterations_);
}

Result<OpReport> Editor::bone_pc(int bone, int pc, double value) {
  if (auto st = ensure_mode(EditMode::kAnatomical); !st) return st;
  (bone == 0 ? state_.skull_pc : state_.jaw_pc)[pc] = value;
  update_bones();
  return solve("bone", solve_iterations_);
}

Result<OpReport> Editor::move_jaw(const Vec3& translate, const Vec3& rotate_deg) {
  if (auto st = ensure_mode(EditMode::kAnatomical); !st) return st;
  state_.jaw_translate = translate;
  state_.jaw_rotate = rotate_deg;
  update_bones();
  return solve("bone_move", solve_iterations_);
}

// docs/design.md#baking: each patch mean becomes the blended face in the patch's frame
// (alpha = 0), each anatomical sample's residual against the current bone becomes its offset.
Status Editor::bake_now() {
  const auto X = face();
  for (size_t k = 0; k < model_.patches.size(); ++k) {
    Patch& p = model_.patches[k];
    PatchParams& q = state_.params[k];
    for (size_t i = 0; i < p.vertices.size(); ++i)
      p.mean.row(i) = (q.R.transpose() * (X[p.vertices[i]] - q.t)).transpose();
    q.alpha.setZero();
  }
  for (AnatomicalSample& a : model_.samples) {
    const BoneModel& bm = a.bone == 0 ? model_.skull : model_.jaw;
    const std::vector<Vec3>& V = a.bone == 0 ? state_.bones.skull : state_.bones.jaw;
    Vec3 b, n;
    sample_on_bone(a, bm, V, &b, &n);
    const Vec3 r = X[a.vertex] - b - a.thickness * n;
    Vec3 e1, e2, nn;
    sample_frame(a, bm, V, &e1, &e2, &nn);
    a.offset += Vec3(e1.dot(r), e2.dot(r), nn.dot(r));
  }
  state_.jaw_pivot += state_.jaw_translate;  // the rotation is about the pivot
  state_.baked_bones = state_.bones;
  state_.baked_face = X;
  state_.drags.clear();
  state_.holds.clear();
  state_.anatomy_scale.clear();
  state_.projections.clear();
  state_.sliders.clear();
  state_.skull_pc.setZero();
  state_.jaw_pc.setZero();
  state_.jaw_translate.setZero();
  state_.jaw_rotate.setZero();
  for (size_t k = 0; k < model_.patches.size(); ++k) state_.means[k] = model_.patches[k].mean;
  for (size_t j = 0; j < model_.samples.size(); ++j) state_.offsets[j] = model_.samples[j].offset;
  if (solver_) return solver_->model_changed(model_);
  return Ok{};
}

Result<OpReport> Editor::bake() {
  if (auto st = bake_now(); !st) return fail("bake: " + st.error());
  return unsolved("bake");
}

// An edit of another mode bakes first (docs/design.md#baking); part of that edit's undo step.
Status Editor::ensure_mode(EditMode mode) {
  if (mode == state_.mode) return Ok{};
  if (auto st = bake_now(); !st) return fail("mode: " + st.error());
  state_.mode = mode;
  return Ok{};
}

Result<OpReport> Editor::set_mode(EditMode mode) {
  if (auto st = ensure_mode(mode); !st) return st;
  return unsolved("mode");
}

Result<OpReport> Editor::set_symmetry(bool on) {
  state_.symmetry = on;
  return unsolved("symmetry");
}

Result<OpReport> Editor::set_bones_follow(bool on) {
  state_.bones_follow = on;
  return unsolved("bones_follow");
}

// Undo and redo move whole states between the stacks; a failed restore leaves both stacks.
Result<OpReport> Editor::undo() {
  if (undo_.empty()) return fail("undo: nothing to undo");
  State now = state_;
  if (auto st = restore(undo_.back()); !st) {
    (void)restore(std::move(now));
    return fail("undo: " + st.error());
  }
  undo_.pop_back();
  redo_.push_back(std::move(now));
  return unsolved("undo");
}

// Undo during a gesture: back to where it began, the redo history as it was then.
Result<OpReport> Editor::cancel_gesture() {
  State now = state_;
  if (auto st = restore(undo_.back()); !st) {
    (void)restore(std::move(now));
    return fail("undo: " + st.error());
  }
  undo_.pop_back();
  redo_ = std::move(gesture_redo_);
  gesture_redo_.clear();
  draws_ = gesture_draws_;  // as if it had not begun: a replay of the log draws the same holds
  gesture_.clear();
  return unsolved("undo");
}

Result<OpReport> Editor::redo() {
  if (redo_.empty()) return fail("redo: nothing to redo");
  State now = state_;
  if (auto st = restore(redo_.back()); !st) {
    (void)restore(std::move(now));
    return fail("redo: " + st.error());
  }
  redo_.pop_back();
  undo_.push_back(std::move(now));
  return unsolved("redo");
}

Result<OpReport> Editor::random_face(uint64_t seed, double scale) {
  if (auto st = ensure_mode(EditMode::kSemantic); !st) return st;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  // Each feature a normal draw with a quarter of the corpus' range as its deviation.
  for (const SemanticDirection& s : model_.semantics)
    state_.sliders[s.name] = {scale * 0.25 * (s.hi - s.lo) * g(rng), std::nullopt};
  update_bones();
  return solve("random", solve_iterations_);
}

}  // namespace facesculpt
