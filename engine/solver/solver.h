// The ALM solve (docs/design.md#energy, #solver; paper §3): the interface both backends implement, and what they share:
// the constraint set, the patch parameters, validation and blending.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "model/model.h"
#include "result.h"

namespace facesculpt {

struct PositionTarget {  // E_P: vertex v pulled to p
  int vertex = -1;
  Vec3 target = Vec3::Zero();
  double weight = 1;
};

struct ProjectionTarget {  // E_M: vertex v's projection pulled to q (normalized device coordinates)
  int vertex = -1;
  Eigen::Vector2d target = Eigen::Vector2d::Zero();
  double weight = 1;
  // The projection of v's mirror image (-x, y, z) is pulled to q instead: the mirror handle of
  // a symmetric 2D drag, in the same view (docs/design.md#symmetry).
  bool mirrored = false;
};

struct EnergyWeights {  // lambda per term (docs/design.md#weights) and the Tikhonov weight on alpha
  double projection = 10, position = 30, overlap = 0.8, anatomy = 500;
  double tikhonov = 1e-3;  // per unit of alpha^2, relative to a mode's standard deviation (see docs)
};

// The bones' PCA coefficients c (C: skull's, then jaw's; standard deviations) as unknowns of
// the solve (docs/design.md#bone-inference). About the bones the solve is given, which are
// posed from c0, sample j's bone point and bone-to-skin direction are taken as
//   b_j(c) = b_j + Pb_j (c - c0)   (exact but for a bake offset, which turns with the triangle),
//   n_j(c) = n_j + Pn_j (c - c0)   (to first order: n turns with its triangle),
// and the energy gains prior |c|^2. A sample whose E_A a drag released (anatomy_scale s_j < 1)
// keeps the rest of its weight, (1 - s_j), on the bones' side alone: there its residual reads
// the skin as it stood at the solve's start, so the skin the user moved tells the bones where
// to go without being held back by them.
struct BoneUnknowns {
  Eigen::VectorXd c0;      // C
  Eigen::MatrixXd point;   // 3S x C: rows 3j..3j+2 are Pb_j
  Eigen::MatrixXd normal;  // 3S x C: Pn_j
  double prior = 0;        // > 0 when C > 0
  int count() const { return int(c0.size()); }
};

struct ConstraintSet {
  std::vector<PositionTarget> positions;
  std::vector<ProjectionTarget> projections;
  Eigen::Matrix4d view_projection = Eigen::Matrix4d::Identity();
  EnergyWeights weights;
  // Per anatomical sample, a factor in [0, 1] on its E_A weight (empty: all 1). A direct drag
  // releases the anatomy inside its region of influence, where the user overrides it.
  std::vector<double> anatomy_scale;
  // Empty (count() 0): the bones are fixed, as in the paper. Only backends whose
  // solves_bones() is true take them.
  BoneUnknowns bones;
};

// Current bone shapes and poses: skull and jaw vertex positions in the head frame.
struct BoneState {
  std::vector<Vec3> skull, jaw;
};
BoneState rest_bones(const Model& model);
// Every anatomical sample's bone point and bone-to-skin direction on `bones` (sample_on_bone).
//   points, directions  #samples each
void samples_on_bones(const Model& model, const BoneState& bones, std::vector<Vec3>* points,
                      std::vector<Vec3>* directions);

// Per patch: x_v = R (U_v + D_v alpha) + t.
struct PatchParams {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Vec3 t = Vec3::Zero();
  Eigen::VectorXd alpha;
};
// The parameters that reproduce the model's mean face (R = I, t = patch centroid, alpha = 0).
std::vector<PatchParams> rest_params(const Model& model);

// Patch p's prediction of its vertex `local`: x = R (U + D alpha) + t.
inline Vec3 patch_prediction(const Patch& p, int local, const PatchParams& q) {
  return q.R * (p.mean.row(local).transpose() + p.modes.middleRows(3 * local, 3) * q.alpha) + q.t;
}

// E_A's residual for sample a before its weight (docs/design.md#energy): the skin point x
// against the current bone point b plus the subspace's bone offset, then the thickness along
// the (subspace-adjusted) bone-to-skin direction n: x - (b + B alpha) - d(alpha) (n + N alpha),
// with alpha the sample's patch's coefficients. The offsets stay in the head frame of the mean
// bone: turning them with the bone measured worse.
inline Vec3 anatomy_residual(const AnatomicalSample& a, const Vec3& x, const Vec3& b, const Vec3& n,
                             const Eigen::VectorXd& alpha) {
  const double d = a.thickness + a.d_thickness.dot(alpha);
  return x - (b + a.d_point * alpha) - d * (n + a.d_normal * alpha);
}

// The Levenberg damping schedule of the Gauss-Newton steps (docs/design.md#levenberg): each
// step solves (H + mu diag(H)) dx = -g. An accepted step (E did not rise) trusts
// the model more, mu = max(mu / decrease, min_mu); a rejected one retries shorter,
// mu *= increase; `max_rejections` rejections in a row end the solve (no damping finds a
// decrease: a minimum to numerical precision). A small decrease ends the solve only for a step
// taken at mu <= kConvergedMu: a step shortened by heavier damping gains little because it is
// short, not because the minimum is near. Both backends follow it.
struct LevenbergOptions {
  static constexpr double kConvergedMu = 1e-2;  // min_mu must not exceed it (validate_levenberg)
  double initial_mu = 1e-4;
  double decrease = 3;  // >= 1 (validate_levenberg)
  double increase = 8;  // > 1
  double min_mu = 1e-8;
  int max_rejections = 10;
};

struct SolveOptions {
  int max_iterations = 30;            // Gauss-Newton iterations (accepted or not)
  double relative_tolerance = 1e-6;   // stop when an accepted step lowers E by less than this fraction
  double absolute_tolerance = 1e-10;  // or when E itself is below this (mm^2): nothing left to gain
  int max_pcg_iterations = 200;
  double pcg_tolerance = 1e-8;  // relative residual norm
  int threads = 0;              // CPU threads (0: the machine's cores)
  LevenbergOptions levenberg;
};

struct SolveReport {
  int gn_iterations = 0, pcg_iterations = 0;  // pcg_iterations: summed over the PCG calls
  double pcg_residual = 0;                    // the last PCG call's |r| / |b| where it stopped
  double initial_energy = 0, final_energy = 0;
  std::vector<double> accepted_energies;  // energy after each accepted step
  int unknowns = 0, residuals = 0;
  Eigen::VectorXd bone_coefficients;  // the solved c (C), when the bones were unknowns
  // Device backends: bytes moved host -> device and back, and compute dispatches run (0 on CPU).
  uint64_t h2d_bytes = 0, d2h_bytes = 0;
  int dispatches = 0;
};

// What a solve answers when the energy at its start is not finite; a projection target whose
// vertex is at or behind the camera (w <= 0) counts as infinite energy (docs/design.md#energy).
inline constexpr const char* kNotFiniteAtStart =
    "solve: the energy at the start is not finite (NaN or Inf parameters, or a projection target's vertex at or "
    "behind the camera)";

// Rejects what no solve should see: vertex out of range, NaN/Inf, negative weights, no
// constraints at all. One line naming the offending entry.
Status validate_constraints(const Model& model, const BoneState& bones, const ConstraintSet& constraints);
// validate_constraints, and for a backend that cannot take the bones as unknowns a refusal of
// constraints that ask for them, naming `backend`.
Status validate_fixed_bones(const char* backend, const Model& model, const BoneState& bones,
                            const ConstraintSet& constraints);

// Blended face: each vertex the weighted mean of its patches' predictions. #V positions.
std::vector<Vec3> blend(const Model& model, const std::vector<PatchParams>& params);

class Solver {
 public:
  virtual ~Solver() = default;
  virtual const char* name() const = 0;
  // Whether solve() takes the bones as unknowns (ConstraintSet::bones); others refuse them.
  virtual bool solves_bones() const { return false; }
  // The model's patch means changed in place (baking): backends that keep a copy refresh it.
  virtual Status model_changed(const Model&) { return Ok{}; }
  // Solves from `params` (warm start) and leaves the result there.
  virtual Result<SolveReport> solve(const Model& model, const BoneState& bones, const ConstraintSet& constraints,
                                    std::vector<PatchParams>* params, const SolveOptions& options) = 0;

  // Backends that keep the parameters where they solve (the Vulkan device) let the frames of
  // a gesture stay there (docs/design.md#vulkan): keep() makes `params` the kept ones and
  // their blend the shown face (moving them only if they differ from what is kept);
  // solve_kept() warm-starts from the kept parameters and leaves the result and its blend
  // there, nothing read back but the report. Others keep nothing (keeps_params() false).
  virtual bool keeps_params() const { return false; }
  virtual Status keep(const std::vector<PatchParams>&) { return fail(std::string(name()) + ": keeps no parameters"); }
  virtual Result<SolveReport> solve_kept(const BoneState&, const ConstraintSet&, const SolveOptions&) {
    return fail(std::string(name()) + ": keeps no parameters");
  }
  // solve_kept without blocking: submit_kept starts it; poll_kept gives nothing while it runs
  // and its report once it is over (with `wait`, blocks until then). One at a time.
  virtual Status submit_kept(const BoneState&, const ConstraintSet&, const SolveOptions&) {
    return fail(std::string(name()) + ": keeps no parameters");
  }
  virtual Result<std::optional<SolveReport>> poll_kept(bool /*wait*/) {
    return fail(std::string(name()) + ": keeps no parameters");
  }
};

}  // namespace facesculpt
