// The sculpting core (SPEC 4, issue 6): the model being edited, the bones, the constraints of
// the current mode, the baked state and the history, with one call per user operation. The
// CLI (`facesculpt sculpt`) and the studio are thin drivers over it.
//
// Edits accumulate within a mode, as in the paper, until baked; switching mode bakes first.
// Each operation re-solves with the mode's weights (SPEC 5) from the current parameters (warm
// start) and is one step of the undo history.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "solver/solver.h"

namespace facesculpt {

enum class EditMode { kDirect, kSemantic, kAnatomical };
const char* mode_name(EditMode mode);
Result<EditMode> parse_mode(const std::string& name);
EnergyWeights mode_weights(EditMode mode);

// A perspective view of the head for 2D drags; pixel (0, 0) is the top-left corner.
struct View {
  Vec3 eye = Vec3(0, 0, 600), target = Vec3::Zero(), up = Vec3(0, 1, 0);
  double fov_deg = 30;
  int width = 800, height = 800;
};
Eigen::Matrix4d view_projection(const View& view);  // head frame -> clip coordinates
Eigen::Vector2d pixels_to_ndc(const View& view, const Eigen::Vector2d& px);
Eigen::Vector2d project_to_pixels(const View& view, const Vec3& x);

// A region of influence: free (or fully edited) within `inner` mm of `center`, a smooth
// falloff to `outer`, untouched beyond.
struct Region {
  Vec3 center = Vec3::Zero();
  double inner = 15, outer = 40;
};
double region_weight(const Region& r, const Vec3& x);  // 1 inside inner, 0 beyond outer

struct OpReport {
  std::string op;
  bool solved = false;
  double solve_ms = 0;
  int gn_iterations = 0, pcg_iterations = 0;
  double energy_before = 0, energy_after = 0;
};

class Editor {
 public:
  // The editor keeps its own copy of the model (baking rewrites the patch means); make the
  // solver for model() and hand it over with set_solver before the first edit.
  explicit Editor(Model model, uint64_t seed = 1);
  Editor(const Editor&) = delete;
  Editor& operator=(const Editor&) = delete;
  void set_solver(Solver* solver) { solver_ = solver; }
  const Model& model() const { return model_; }

  Result<OpReport> set_mode(EditMode mode);
  // Drags `vertex` to `target`; vertices within `inner` mm are free, between inner and outer
  // held with a weight rising smoothly to 1, and a random 5% beyond `outer` held in place.
  Result<OpReport> drag(int vertex, const Vec3& target, double inner, double outer);
  // Moves the target of the gesture begun by the last drag (same vertex), without a new undo
  // step or region: the studio calls it as the mouse moves, with few iterations per frame
  // (warm-started), and once more with the full count on release.
  Result<OpReport> drag_move(int vertex, const Vec3& target, int max_iterations);
  // As drag, but the vertex's projection in `view` is pulled to pixel `px` (it may slide along
  // its ray). Earlier 2D targets of another view become 3D targets where they are.
  Result<OpReport> drag2d(int vertex, const View& view, const Eigen::Vector2d& px, double inner, double outer);
  // A semantic slider, in the feature's unit relative to the baked face (age: years, bmi:
  // kg/m^2, gender and ethnicities: fractions), globally (the bones follow) or in a region.
  Result<OpReport> semantic(const std::string& feature, double value, const std::optional<Region>& region);
  // Moves the slider of the gesture begun by the last semantic() of the same feature (a slider
  // being dragged), without a new undo step, solved with `max_iterations` (warm start).
  Result<OpReport> semantic_move(const std::string& feature, double value, int max_iterations);
  // A bone PCA slider in standard deviations: bone 0 the skull, 1 the jaw.
  Result<OpReport> bone_pc(int bone, int pc, double value);
  Result<OpReport> bone_pc_move(int bone, int pc, double value, int max_iterations);  // as semantic_move
  // The jaw's rigid pose relative to the baked one: rotation (degrees, about x, y, z) about
  // the condyle pivot, then translation (mm).
  Result<OpReport> move_jaw(const Vec3& translate, const Vec3& rotate_deg);
  Result<OpReport> bake();
  Result<OpReport> set_symmetry(bool on);
  Result<OpReport> undo();
  Result<OpReport> redo();
  // A random plausible face: the semantic sliders drawn from the corpus' ranges (scaled), the
  // bones following, solved in semantic mode.
  Result<OpReport> random_face(uint64_t seed, double scale);

  std::vector<Vec3> face() const { return blend(model_, state_.params); }
  const BoneState& bones() const { return state_.bones; }
  EditMode mode() const { return state_.mode; }
  bool symmetry() const { return state_.symmetry; }
  const std::vector<PatchParams>& params() const { return state_.params; }
  ConstraintSet constraints() const;  // of the current mode, with its weights
  // A slider's value (0 when unset), a bone PCA coefficient, the jaw's pose: for a UI.
  double slider(const std::string& feature) const {
    auto it = state_.sliders.find(feature);
    return it == state_.sliders.end() ? 0.0 : it->second.first;
  }
  double bone_coefficient(int bone, int pc) const {
    const Eigen::VectorXd& c = bone == 0 ? state_.skull_pc : state_.jaw_pc;
    return pc >= 0 && pc < c.size() ? c[pc] : 0.0;
  }
  const Vec3& jaw_translate() const { return state_.jaw_translate; }
  const Vec3& jaw_rotate_deg() const { return state_.jaw_rotate; }
  size_t undo_depth() const { return undo_.size(); }
  size_t redo_depth() const { return redo_.size(); }

 private:
  struct State {
    EditMode mode = EditMode::kDirect;
    bool symmetry = false;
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

  Status check_vertex(int v) const;
  Status ensure_mode(EditMode mode);
  void push_history();
  void restore(State s);
  void update_bones();
  void add_drag_region(int vertex, double inner, double outer, const std::vector<Vec3>& X);
  Result<OpReport> solve(const std::string& op, int max_iterations = 30);
  Status bake_now();

  Model model_;
  Solver* solver_ = nullptr;
  uint64_t seed_;
  uint64_t draws_ = 0;  // random draws so far: each region's holds differ, reproducibly
  // The gesture the last op began, which the *_move calls may continue: "drag:V",
  // "semantic:FEATURE" or "bone:B:PC"; empty after any other op.
  std::string gesture_;
  State state_;
  std::vector<State> undo_, redo_;
};

}  // namespace facesculpt
