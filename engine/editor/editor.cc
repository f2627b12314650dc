#include "editor/editor.h"

#include <chrono>
#include <cmath>
#include <random>

#include "solver/alm_problem.h"
#include "solver/bone_frame.h"
#include "solver/scenarios.h"

namespace facesculpt {
namespace {

constexpr double kHoldFraction = 0.05;  // SPEC 4: a random 5% of the vertices outside a region
// The dragged point weighs 100 holds: the handle goes where the user puts it, and the model
// decides how the rest follows (at weight 1, E_O and the patches' PCA spans hold a 10 mm nose
// drag to 4.4 mm).
constexpr double kHandleWeight = 100;

Vec3 mirrored(const Vec3& x) { return Vec3(-x.x(), x.y(), x.z()); }  // the head frame's midplane x = 0
const std::string kMirrorSuffix = "#mirror";  // a slider entry made by symmetry

// The feature a slider entry is for ("age#mirror" -> "age").
std::string feature_of(const std::string& key) { return key.substr(0, key.find('#')); }

Eigen::Matrix3d rotation_deg(const Vec3& r) {
  const double k = M_PI / 180;
  return (Eigen::AngleAxisd(r.z() * k, Vec3::UnitZ()) * Eigen::AngleAxisd(r.y() * k, Vec3::UnitY()) *
          Eigen::AngleAxisd(r.x() * k, Vec3::UnitX()))
      .toRotationMatrix();
}

}  // namespace

const char* mode_name(EditMode m) {
  switch (m) {
    case EditMode::kDirect: return "direct";
    case EditMode::kSemantic: return "semantic";
    case EditMode::kAnatomical: return "anatomical";
  }
  return "?";
}

Result<EditMode> parse_mode(const std::string& name) {
  if (name == "direct") return EditMode::kDirect;
  if (name == "semantic") return EditMode::kSemantic;
  if (name == "anatomical") return EditMode::kAnatomical;
  return fail("unknown mode '" + name + "' (direct, semantic, anatomical)");
}

EnergyWeights mode_weights(EditMode m) {
  switch (m) {
    case EditMode::kDirect: return direct_weights();
    case EditMode::kSemantic: return semantic_weights();
    case EditMode::kAnatomical: return anatomical_weights();
  }
  return direct_weights();
}

Eigen::Matrix4d view_projection(const View& v) {
  const Vec3 f = (v.target - v.eye).normalized();
  const Vec3 s = f.cross(v.up).normalized();
  const Vec3 u = s.cross(f);
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  view.block<1, 3>(0, 0) = s.transpose();
  view.block<1, 3>(1, 0) = u.transpose();
  view.block<1, 3>(2, 0) = -f.transpose();
  view(0, 3) = -s.dot(v.eye);
  view(1, 3) = -u.dot(v.eye);
  view(2, 3) = f.dot(v.eye);
  const double aspect = double(v.width) / v.height, t = 1 / std::tan(v.fov_deg * M_PI / 360);
  const double near = 10, far = 5000;
  Eigen::Matrix4d proj = Eigen::Matrix4d::Zero();
  proj(0, 0) = t / aspect;
  proj(1, 1) = t;
  proj(2, 2) = -(far + near) / (far - near);
  proj(2, 3) = -2 * far * near / (far - near);
  proj(3, 2) = -1;
  return proj * view;
}

// NDC y points up; pixel rows go down.
Eigen::Vector2d pixels_to_ndc(const View& v, const Eigen::Vector2d& px) {
  return {2 * px.x() / v.width - 1, 1 - 2 * px.y() / v.height};
}

Eigen::Vector2d project_to_pixels(const View& v, const Vec3& x) {
  const Eigen::Vector4d h = view_projection(v) * x.homogeneous();
  return {(h.x() / h.w() + 1) * 0.5 * v.width, (1 - h.y() / h.w()) * 0.5 * v.height};
}

double region_weight(const Region& r, const Vec3& x) {
  const double d = (x - r.center).norm();
  if (d <= r.inner) return 1;
  if (d >= r.outer) return 0;
  const double s = (r.outer - d) / (r.outer - r.inner);
  return s * s * (3 - 2 * s);  // smoothstep
}

Editor::Editor(Model model, uint64_t seed) : model_(std::move(model)), seed_(seed) {
  for (const Patch& p : model_.patches) state_.means.push_back(p.mean);
  state_.offsets.assign(model_.samples.size(), Vec3::Zero());
  state_.baked_bones = rest_bones(model_);
  state_.bones = state_.baked_bones;
  state_.jaw_pivot = model_.jaw.pivot;
  state_.baked_face = model_.mean_face;
  state_.params = rest_params(model_);
  state_.skull_pc = Eigen::VectorXd::Zero(model_.skull.variance.size());
  state_.jaw_pc = Eigen::VectorXd::Zero(model_.jaw.variance.size());
}

Status Editor::check_vertex(int v) const {
  if (v < 0 || v >= static_cast<int>(model_.mean_face.size()))
    return fail("vertex " + std::to_string(v) + " out of range (the model has " +
                std::to_string(model_.mean_face.size()) + ")");
  return Ok{};
}

void Editor::push_history() {
  undo_.push_back(state_);
  redo_.clear();
}

// Puts a snapshot back: the model's baked means and offsets too, so that the face is exact.
void Editor::restore(State s) {
  state_ = std::move(s);
  for (size_t k = 0; k < model_.patches.size(); ++k) model_.patches[k].mean = state_.means[k];
  for (size_t j = 0; j < model_.samples.size(); ++j) model_.samples[j].offset = state_.offsets[j];
  if (solver_) solver_->model_changed(model_);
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
      const bool sampled = u(rng) < kHoldFraction;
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

// Bones: the baked ones, the PCA sliders, the global semantic sliders, then the jaw's pose.
void Editor::update_bones() {
  BoneState b = state_.baked_bones;
  auto add_pcs = [](const BoneModel& m, const Eigen::VectorXd& c, std::vector<Vec3>* V) {
    for (int k = 0; k < c.size(); ++k)
      if (c[k] != 0)
        for (size_t v = 0; v < V->size(); ++v)
          (*V)[v] += c[k] * std::sqrt(m.variance[k]) * m.modes.block(3 * v, k, 3, 1);
  };
  add_pcs(model_.skull, state_.skull_pc, &b.skull);
  add_pcs(model_.jaw, state_.jaw_pc, &b.jaw);
  for (const auto& [name, slider] : state_.sliders) {
    if (slider.second) continue;  // a local edit leaves the bones
    for (const SemanticDirection& s : model_.semantics)
      if (s.name == feature_of(name)) {
        for (size_t v = 0; v < b.skull.size(); ++v) b.skull[v] += slider.first * s.skull[v];
        for (size_t v = 0; v < b.jaw.size(); ++v) b.jaw[v] += slider.first * s.jaw[v];
      }
  }
  const Eigen::Matrix3d R = rotation_deg(state_.jaw_rotate);
  for (Vec3& v : b.jaw) v = R * (v - state_.jaw_pivot) + state_.jaw_pivot + state_.jaw_translate;
  state_.bones = std::move(b);
}

Result<OpReport> Editor::solve(const std::string& op, int max_iterations) {
  OpReport r;
  r.op = op;
  if (!solver_) return fail(op + ": no solver");
  const ConstraintSet c = constraints();
  if (c.positions.empty() && c.projections.empty() && state_.mode != EditMode::kAnatomical) {
    r.solved = false;  // nothing to solve for (a fresh mode)
    return r;
  }
  const auto t0 = std::chrono::steady_clock::now();
  SolveOptions opt;
  opt.max_iterations = max_iterations;
  auto rep = solver_->solve(model_, state_.bones, c, &state_.params, opt);
  r.solve_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!rep) return fail(op + ": " + rep.error());
  r.solved = true;
  r.gn_iterations = rep->gn_iterations;
  r.pcg_iterations = rep->pcg_iterations;
  r.energy_before = rep->initial_energy;
  r.energy_after = rep->final_energy;
  return r;
}

void Editor::add_drag_region(int vertex, double inner, double outer, const std::vector<Vec3>& X) {
  // The new region replaces older holds inside it.
  const Vec3 c = X[vertex];
  std::vector<PositionTarget> kept;
  for (const PositionTarget& t : state_.holds)
    if ((X[t.vertex] - c).norm() >= outer) kept.push_back(t);
  state_.holds = std::move(kept);
  auto targets = drag_targets(X, vertex, X[vertex], inner, outer, kHoldFraction, seed_ + ++draws_);
  // Inside the region the user overrides the anatomy: E_A fades out towards the centre (it
  // would otherwise hold the skin at the corpus' thickness against the drag).
  const Region region{c, inner, outer};
  if (state_.anatomy_scale.empty()) state_.anatomy_scale.assign(model_.samples.size(), 1.0);
  for (size_t j = 0; j < model_.samples.size(); ++j)
    state_.anatomy_scale[j] = std::min(state_.anatomy_scale[j], 1 - region_weight(region, X[model_.samples[j].vertex]));
  state_.holds.insert(state_.holds.end(), targets.begin() + 1, targets.end());
}

Result<OpReport> Editor::drag(int vertex, const Vec3& target, double inner, double outer) {
  if (auto st = check_vertex(vertex); !st) return fail("drag: " + st.error());
  if (!target.allFinite() || !std::isfinite(inner) || !std::isfinite(outer) || inner < 0 || outer <= inner)
    return fail("drag: the target must be finite and 0 <= inner < outer");
  push_history();
  if (auto st = ensure_mode(EditMode::kDirect); !st) return fail(st.error());
  const auto X = face();
  std::vector<std::pair<int, Vec3>> edits = {{vertex, target}};
  const int m = model_.mirror.empty() ? vertex : model_.mirror[vertex];
  if (state_.symmetry && m != vertex) edits.push_back({m, mirrored(target)});
  for (auto [v, p] : edits) add_drag_region(v, inner, outer, X);
  for (auto [v, p] : edits) {
    std::erase_if(state_.drags, [&](const PositionTarget& t) { return t.vertex == v; });
    std::erase_if(state_.holds, [&](const PositionTarget& t) { return t.vertex == v; });
    state_.drags.push_back({v, p, kHandleWeight});
  }
  gesture_ = "drag:" + std::to_string(vertex);
  return solve("drag");
}

Result<OpReport> Editor::drag_move(int vertex, const Vec3& target, int max_iterations) {
  if (gesture_ != "drag:" + std::to_string(vertex))
    return fail("drag_move: no drag of vertex " + std::to_string(vertex) + " to continue");
  if (!target.allFinite() || max_iterations < 1) return fail("drag_move: the target must be finite");
  const int m = model_.mirror.empty() ? vertex : model_.mirror[vertex];
  for (PositionTarget& t : state_.drags) {
    if (t.vertex == vertex) t.target = target;
    if (state_.symmetry && m != vertex && t.vertex == m) t.target = mirrored(target);
  }
  return solve("drag", max_iterations);
}

Result<OpReport> Editor::drag2d(int vertex, const View& view, const Eigen::Vector2d& px, double inner, double outer) {
  gesture_.clear();
  if (auto st = check_vertex(vertex); !st) return fail("drag2d: " + st.error());
  if (!px.allFinite() || view.width <= 0 || view.height <= 0 || !(view.fov_deg > 0 && view.fov_deg < 180) ||
      !view.eye.allFinite() || !view.target.allFinite() || !view.up.allFinite() || (view.eye - view.target).norm() == 0)
    return fail("drag2d: the view or the pixel is invalid");
  if (!std::isfinite(inner) || !std::isfinite(outer) || inner < 0 || outer <= inner)
    return fail("drag2d: 0 <= inner < outer is required");
  push_history();
  if (auto st = ensure_mode(EditMode::kDirect); !st) return fail(st.error());
  const auto X = face();
  const Eigen::Matrix4d vp = view_projection(view);
  if (!state_.projections.empty() && !vp.isApprox(state_.view_projection)) {
    for (const ProjectionTarget& t : state_.projections) state_.drags.push_back({t.vertex, X[t.vertex], 1.0});
    state_.projections.clear();
  }
  state_.view_projection = vp;
  add_drag_region(vertex, inner, outer, X);
  std::erase_if(state_.projections, [&](const ProjectionTarget& t) { return t.vertex == vertex; });
  std::erase_if(state_.drags, [&](const PositionTarget& t) { return t.vertex == vertex; });
  // The residual in NDC is 2 / width of a pixel: weigh it in pixels (about a millimetre at
  // arm's length), as a handle.
  const double half = 0.5 * std::max(view.width, view.height);
  state_.projections.push_back({vertex, pixels_to_ndc(view, px), kHandleWeight * half * half});
  return solve("drag2d");
}

Result<OpReport> Editor::semantic(const std::string& feature, double value, const std::optional<Region>& region) {
  gesture_.clear();
  bool known = false;
  for (const SemanticDirection& s : model_.semantics) known |= s.name == feature;
  if (!known) return fail("semantic: unknown feature '" + feature + "'");
  if (!std::isfinite(value)) return fail("semantic: value is NaN or Inf");
  if (region && (!region->center.allFinite() || region->inner < 0 || region->outer <= region->inner))
    return fail("semantic: the region needs a finite centre and 0 <= inner < outer");
  push_history();
  if (auto st = ensure_mode(EditMode::kSemantic); !st) return fail(st.error());
  state_.sliders[feature] = {value, region};
  state_.sliders.erase(feature + kMirrorSuffix);
  if (state_.symmetry && region && std::abs(region->center.x()) > 1e-6) {
    Region m = *region;  // the mirrored region, as a second entry of the same feature
    m.center = mirrored(m.center);
    state_.sliders[feature + kMirrorSuffix] = {value, m};
  }
  update_bones();
  gesture_ = "semantic:" + feature;
  return solve("semantic");
}

Result<OpReport> Editor::semantic_move(const std::string& feature, double value, int max_iterations) {
  if (gesture_ != "semantic:" + feature) return fail("semantic_move: no slider gesture of '" + feature + "' to continue");
  if (!std::isfinite(value) || max_iterations < 1) return fail("semantic_move: value is NaN or Inf");
  state_.sliders[feature].first = value;
  auto m = state_.sliders.find(feature + kMirrorSuffix);
  if (m != state_.sliders.end()) m->second.first = value;
  update_bones();
  return solve("semantic", max_iterations);
}

Result<OpReport> Editor::bone_pc(int bone, int pc, double value) {
  gesture_.clear();
  if (bone != 0 && bone != 1) return fail("bone: unknown bone (skull or jaw)");
  Eigen::VectorXd& c = bone == 0 ? state_.skull_pc : state_.jaw_pc;
  if (pc < 0 || pc >= c.size())
    return fail("bone: pc " + std::to_string(pc) + " out of range (" + std::to_string(c.size()) + " modes)");
  if (!std::isfinite(value)) return fail("bone: value is NaN or Inf");
  push_history();
  if (auto st = ensure_mode(EditMode::kAnatomical); !st) return fail(st.error());
  (bone == 0 ? state_.skull_pc : state_.jaw_pc)[pc] = value;
  update_bones();
  gesture_ = "bone:" + std::to_string(bone) + ":" + std::to_string(pc);
  return solve("bone");
}

Result<OpReport> Editor::bone_pc_move(int bone, int pc, double value, int max_iterations) {
  if (gesture_ != "bone:" + std::to_string(bone) + ":" + std::to_string(pc))
    return fail("bone_move: no bone slider gesture to continue");
  if (!std::isfinite(value) || max_iterations < 1) return fail("bone: value is NaN or Inf");
  (bone == 0 ? state_.skull_pc : state_.jaw_pc)[pc] = value;
  update_bones();
  return solve("bone", max_iterations);
}

Result<OpReport> Editor::move_jaw(const Vec3& translate, const Vec3& rotate_deg) {
  gesture_.clear();
  if (!translate.allFinite() || !rotate_deg.allFinite()) return fail("bone_move: NaN or Inf");
  push_history();
  if (auto st = ensure_mode(EditMode::kAnatomical); !st) return fail(st.error());
  state_.jaw_translate = translate;
  state_.jaw_rotate = rotate_deg;
  update_bones();
  return solve("bone_move");
}

// SPEC 4: each patch mean becomes the blended face in the patch's frame (alpha = 0), each
// anatomical sample's residual against the current bone becomes its offset.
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
    const Triangle& t = bm.triangles[a.triangle];
    Vec3 e1, e2, nn;
    triangle_frame(V[t.a], V[t.b], V[t.c], a.normal, &e1, &e2, &nn);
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
  gesture_.clear();
  push_history();
  if (auto st = bake_now(); !st) return fail("bake: " + st.error());
  OpReport r;
  r.op = "bake";
  return r;
}

// An edit of another mode bakes first (SPEC 4); part of that edit's undo step.
Status Editor::ensure_mode(EditMode mode) {
  if (mode == state_.mode) return Ok{};
  if (auto st = bake_now(); !st) return fail("mode: " + st.error());
  state_.mode = mode;
  return Ok{};
}

Result<OpReport> Editor::set_mode(EditMode mode) {
  gesture_.clear();
  OpReport r;
  r.op = "mode";
  if (mode == state_.mode) return r;
  push_history();
  if (auto st = ensure_mode(mode); !st) return fail(st.error());
  return r;
}

Result<OpReport> Editor::set_symmetry(bool on) {
  gesture_.clear();
  push_history();
  state_.symmetry = on;
  OpReport r;
  r.op = "symmetry";
  return r;
}

Result<OpReport> Editor::undo() {
  gesture_.clear();
  if (undo_.empty()) return fail("undo: nothing to undo");
  redo_.push_back(state_);
  State s = std::move(undo_.back());
  undo_.pop_back();
  restore(std::move(s));
  OpReport r;
  r.op = "undo";
  return r;
}

Result<OpReport> Editor::redo() {
  gesture_.clear();
  if (redo_.empty()) return fail("redo: nothing to redo");
  undo_.push_back(state_);
  State s = std::move(redo_.back());
  redo_.pop_back();
  restore(std::move(s));
  OpReport r;
  r.op = "redo";
  return r;
}

Result<OpReport> Editor::random_face(uint64_t seed, double scale) {
  gesture_.clear();
  if (!std::isfinite(scale) || scale < 0) return fail("random: scale must be finite and >= 0");
  push_history();
  if (auto st = ensure_mode(EditMode::kSemantic); !st) return fail(st.error());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  // Each feature a normal draw with a quarter of the corpus' range as its deviation.
  for (const SemanticDirection& s : model_.semantics)
    state_.sliders[s.name] = {scale * 0.25 * (s.hi - s.lo) * g(rng), std::nullopt};
  update_bones();
  return solve("random");
}

}  // namespace facesculpt
