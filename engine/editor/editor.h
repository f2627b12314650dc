// The sculpting core (docs/design.md#edit-ops, paper §4): the model being edited, the bones,
// the constraints of the current mode, the baked state, the undo history and the op log, with
// one entry point, apply(op, gesture). The CLI (`facesculpt sculpt`), the studio and bindings
// are thin drivers over it.
//
// Edits accumulate within a mode, as in the paper, until baked; switching mode bakes first.
// Each op re-solves with the mode's weights (docs/design.md#weights) from the current
// parameters (warm start) and is one step of the undo history; an op that fails leaves no
// undo step, no log entry and no change.
#pragma once

#include <chrono>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "editor/edit_mode.h"
#include "editor/edit_op.h"
#include "editor/region.h"
#include "editor/view.h"
#include "solver/bone_fit.h"
#include "solver/gauss_newton.h"
#include "solver/solver.h"

namespace facesculpt {

// The editing model's defaults (docs/design.md#region, #undo).
struct EditorOptions {
  double hold_fraction = 0.05;  // of the vertices outside a region, held where they are
  // The dragged point weighs 100 holds: the handle goes where the user puts it, and the model
  // decides how the rest follows (at weight 1, E_O and the patches' PCA spans hold a 10 mm nose
  // drag to 4.4 mm).
  double handle_weight = 100;
  int iterations = 30;         // Gauss-Newton iterations of a whole op or a gesture's end
  int gesture_iterations = 2;  // per frame while a gesture moves (warm-started)
  // The PCG's relative residual per Gauss-Newton step of those frames: inexact steps, since
  // the next frame goes on from them and the end solves to SolveOptions' 1e-8. Measured by
  // `facesculpt bench --scenario gesture` (docs/performance.md#gestures): at 1e-2 a default-scale
  // drag's frames took 5 CG iterations instead of 29 and ended as close to the released face.
  double gesture_pcg_tolerance = 1e-2;
};

// How an op arrives. A gesture (a drag or a slider the user is moving) begins, moves any number
// of times and ends: one undo step and one log entry (the op given at the end), solved with
// few iterations (warm-started) until it ends; the end solves as the logged op will when a
// session replays it, from where the gesture began, so the replay is exact. Only drag, drag2d,
// semantic, bone and bone_move ops can be gestures; a move or end must continue the gesture
// begun (same vertex, feature or mode). While a gesture is under way, undo cancels it (back to
// where it began; nothing logged) and any other op is refused until it ends.
enum class Gesture { kWhole, kBegin, kMove, kEnd };

struct OpReport {
  std::string op;
  bool solved = false;
  double solve_ms = 0;
  int gn_iterations = 0, pcg_iterations = 0;
  // E at the op's start and end (energy_after <= energy_before); with the bones following the
  // skin, the joint energy of the skin and the bones' fit (Editor::follow_with_bones).
  double energy_before = 0, energy_after = 0;
  uint64_t h2d_bytes = 0, d2h_bytes = 0;  // what its solve moved to and from a device (0 on the CPU)
};

class Editor {
 public:
  // The editor keeps its own copy of the model (baking rewrites the patch means); make the
  // solver for model() and hand it over with set_solver before the first edit.
  explicit Editor(Model model, uint64_t seed = 1, EditorOptions options = {});
  Editor(const Editor&) = delete;
  Editor& operator=(const Editor&) = delete;
  void set_solver(Solver* solver) {
    solver_ = solver;
    backend_note_.clear();
  }
  // The solver the editor uses now: the one set, or its own CPU reference once the device of
  // that one failed (a lost device, exhausted memory: ErrorKind::kDevice). Then the op that
  // met the failure runs again on the CPU, from the state before it, so no op is lost, and
  // backend_note() says what happened; every later op runs on the CPU too.
  const Solver* solver() const { return solver_; }
  const std::string& backend_note() const { return backend_note_; }
  const Model& model() const { return model_; }
  // The model as the editor was made with it: model() with the patch means and sample offsets
  // of before any bake (what a replay of log() from the start needs).
  Model initial_model() const;
  const EditorOptions& options() const { return options_; }
  uint64_t seed() const { return seed_; }

  // Applies one op (validated against the model first). Errors name the op: "drag: ...".
  Result<OpReport> apply(const EditOp& op, Gesture gesture = Gesture::kWhole);
  // Back to the model's mean face with no history, no log, a new seed (opening a session).
  Status reset(uint64_t seed);

  // The non-blocking form of a gesture's move, for a host's frame loop (docs/embedding.md), on
  // a backend that keeps the parameters once the gesture has begun there: submit() sets the
  // move's constraints and starts its solve; poll() gives nothing while the device works and
  // the move's report once it is over (with `wait`, blocks until then); a failed solve undoes
  // the move as apply() would. One at a time: apply() and submit() are refused meanwhile.
  Status submit(const EditOp& op);
  Result<std::optional<OpReport>> poll(bool wait = false);
  bool in_flight() const { return pending_.has_value(); }

  // The face and the parameters. During a gesture on a backend that keeps the parameters
  // (Solver::keeps_params: Vulkan), both stay where the gesture began, and the face the
  // frames solve is the backend's (VulkanSolver::face_buffer); the gesture's end brings them
  // up to date.
  std::vector<Vec3> face() const { return blend(model_, state_.params); }
  const BoneState& bones() const { return state_.bones; }
  EditMode mode() const { return state_.mode; }
  bool symmetry() const { return state_.symmetry; }
  // Direct edits infer the bones from the skin (ops::BonesFollow; docs/design.md#bone-inference).
  bool bones_follow() const { return state_.bones_follow; }
  const std::vector<PatchParams>& params() const { return state_.params; }
  ConstraintSet constraints() const;  // of the current mode, with its weights
  // A slider's value (0 when unset), a bone PCA coefficient, the jaw's pose: for a UI.
  double slider(const std::string& feature) const;
  double bone_coefficient(int bone, int pc) const;
  const Vec3& jaw_translate() const { return state_.jaw_translate; }
  const Vec3& jaw_rotate_deg() const { return state_.jaw_rotate; }
  size_t undo_depth() const { return undo_.size(); }
  size_t redo_depth() const { return redo_.size(); }
  bool in_gesture() const { return !gesture_.empty(); }
  // Every op applied so far, whole ops and ended gestures, in order: the session.
  const std::vector<EditOp>& log() const { return log_; }

 private:
  struct State {
    EditMode mode = EditMode::kDirect;
    bool symmetry = false;
    bool bones_follow = false;
    std::vector<Eigen::MatrixXd> means;  // per patch: its mean (n x 3), as baked
    std::vector<Vec3> offsets;           // per anatomical sample: its bake offset
    BoneState baked_bones;
    Vec3 jaw_pivot = Vec3::Zero();
    std::vector<Vec3> baked_face;
    // The current mode's edits.
    std::vector<PositionTarget> drags, holds;  // dragged vertices; region holds
    std::vector<double> anatomy_scale;         // per sample: E_A released in drag regions (empty: none)
    std::vector<ProjectionTarget> projections;
    Eigen::Matrix4d view_projection = Eigen::Matrix4d::Identity();
    std::map<std::string, std::pair<double, std::optional<Region>>> sliders;
    Eigen::VectorXd skull_pc, jaw_pc;
    Vec3 jaw_translate = Vec3::Zero(), jaw_rotate = Vec3::Zero();
    // The result.
    std::vector<PatchParams> params;
    BoneState bones;
  };
  // A whole op or a gesture's beginning; `vertex` is its point, resolved once by apply (-1: none).
  Result<OpReport> dispatch(const EditOp& op, int vertex);
  Result<OpReport> drag(int vertex, const Vec3& target, double inner, double outer);
  Result<OpReport> drag2d(int vertex, const View& view, const Eigen::Vector2d& px, double inner, double outer);
  Result<OpReport> semantic(const std::string& feature, double value, const std::optional<Region>& region);
  Result<OpReport> bone_pc(int bone, int pc, double value);
  Result<OpReport> move_jaw(const Vec3& translate, const Vec3& rotate_deg);
  Result<OpReport> bake();
  Result<OpReport> set_mode(EditMode mode);
  Result<OpReport> set_symmetry(bool on);
  Result<OpReport> set_bones_follow(bool on);
  // After a direct edit's solve with bones_follow: the skin solved again with the bones'
  // coefficients as unknowns (solve_with_bones); `r` becomes the whole op's report.
  Status follow_with_bones(const ConstraintSet& c, const SolveOptions& opt, OpReport* r);
  Result<OpReport> undo();
  Result<OpReport> redo();
  Result<OpReport> cancel_gesture();
  Result<OpReport> random_face(uint64_t seed, double scale);
  // A gesture's move or end: new values for the constraints it began, no new undo step.
  Result<OpReport> continue_gesture(const EditOp& op, int vertex, int iterations);

  // What a gesture's move sets, snapshot per frame instead of the whole State (params: the
  // host's, when the backend does not keep them).
  struct MoveState {
    std::vector<PositionTarget> drags;
    std::vector<ProjectionTarget> projections;
    std::map<std::string, std::pair<double, std::optional<Region>>> sliders;
    Eigen::VectorXd skull_pc, jaw_pc;
    Vec3 jaw_translate, jaw_rotate;
    BoneState bones;
    std::vector<PatchParams> params;
  };
  MoveState move_state() const;
  Status check_continues(const EditOp& op, int vertex) const;
  Status restore_move(MoveState m);
  Status set_move(const EditOp& op, int vertex);
  Result<OpReport> checked_report(const std::string& op, const SolveReport& rep, double ms) const;
  struct Pending {  // a submitted move
    MoveState before;
    EditOp op;
    std::string name;
    std::chrono::steady_clock::time_point t0;
  };
  std::optional<Pending> pending_;
  std::optional<OpReport> done_;  // a submitted move solved at once (its device had failed)

  int resolve(const PointRef& p) const;  // the vertex a (validated) point means on the face now
  int point_of(const EditOp& op) const;  // resolve of the op's point, or -1 for ops without one
  Status ensure_mode(EditMode mode);
  Status restore(State s);
  BonePose bone_pose() const;  // the bones' base shapes and the jaw's pose, before the PCA coefficients
  void update_bones();
  // A drag's region about `vertex`; with `mirror` != vertex the region pair of a symmetric drag
  // (docs/design.md#symmetry), built together.
  void add_drag_region(int vertex, int mirror, double inner, double outer, const std::vector<Vec3>& X);
  // The vertex a drag of `vertex` also drags: its mirror with symmetry on, unless it is its own
  // (the midplane); else `vertex` itself.
  int drag_partner(int vertex) const;
  Result<OpReport> solve(const std::string& op, int max_iterations);
  Status bake_now();

  Model model_;
  EditorOptions options_;
  Solver* solver_ = nullptr;
  GaussNewtonSolver cpu_;  // where the editor goes on when solver_'s device fails
  std::string backend_note_;
  void use_cpu(const std::string& why);
  Status on_cpu_if_device_failed(Status st);
  template <class R>
  bool falls_back(const R& r);
  uint64_t seed_;
  uint64_t draws_ = 0;         // random draws so far: each region's holds differ, reproducibly
  int solve_iterations_ = 30;  // of the op being applied: fewer while a gesture moves
  // The gesture under way ("drag:V", "drag2d:V", "semantic:FEATURE", "bone:B:PC", "bone_move");
  // empty outside one. A drag's `by` is relative to where its point was when it began.
  std::string gesture_;
  Vec3 gesture_origin_ = Vec3::Zero();
  EditOp gesture_op_ = ops::Bake{};          // the op that began it: its region, which its moves keep
  std::vector<State> gesture_redo_;          // the redo history when the gesture began
  uint64_t gesture_draws_ = 0;               // draws_ when it began
  std::vector<PatchParams> gesture_params_;  // the parameters its first solve started from
  bool kept_ = false;                        // the last solve left its result with the backend only (a gesture frame)
  Gesture gesture_phase_ = Gesture::kWhole;  // of the op being applied
  State state_, initial_;
  std::vector<State> undo_, redo_;
  std::vector<EditOp> log_;
};

}  // namespace facesculpt
