// Bones inferred from the skin (docs/design.md#bone-inference; the paper's future work): the
// skull's and the jaw's PCA coefficients that the skin's anatomical term asks for, so that a
// chin pulled forward brings the jaw with it and a held-out face gets its own skull.
#pragma once

#include <Eigen/Dense>
#include <functional>
#include <vector>

#include "model/model.h"
#include "result.h"
#include "solver/solver.h"

namespace facesculpt {

// How the bones are made from their coefficients: per bone a base shape (#S, #J: before the
// PCA coefficients, unposed) plus sum_k c_k sqrt(var_k) mode_k (c in standard deviations),
// then the jaw's rigid pose x -> R (x - pivot) + pivot + t.
struct BonePose {
  std::vector<Vec3> skull_base, jaw_base;
  Eigen::Matrix3d jaw_rotation = Eigen::Matrix3d::Identity();
  Vec3 jaw_pivot = Vec3::Zero(), jaw_translation = Vec3::Zero();
};
// The pose of the model's mean bones, unmoved.
BonePose rest_pose(const Model& model);
BoneState posed_bones(const Model& model, const BonePose& pose, const Eigen::VectorXd& skull_pc,
                      const Eigen::VectorXd& jaw_pc);

struct BoneFitOptions {
  double anatomy = 500;  // E_A's weight per sample (the mode's), every sample at full weight
  // The prior: |c|^2 costs as much as one unit-weight sample's E_A at this residual (mm) per
  // unit, so a coefficient moves only where many samples agree on it.
  double prior_mm = 2.0;
  int iterations = 5;  // Gauss-Newton steps (each accepted only if it lowers the energy)
};

struct BoneFit {
  Eigen::VectorXd skull_pc, jaw_pc;            // Ks, Kj: standard deviations
  double energy_before = 0, energy_after = 0;  // E_A + prior, at the start and the end
  int iterations = 0;
};

// min over c = (skull_pc, jaw_pc) of sum_j w a_j |x_j - b_j(c) - d_j(alpha) n_j(c)|^2 + w prior_mm^2 |c|^2
// (a_j the sample's weight, docs/design.md#anatomy-weight)
// with the skin fixed: x_j the prediction of sample j's vertex by its patch, d_j and the
// subspace offsets from that patch's alpha, b_j and n_j the sample's point and bone-to-skin
// direction on the bone posed from c. Gauss-Newton from the given coefficients, its Jacobian
// by central differences (the directions turn with the bone's triangles).
Result<BoneFit> fit_bones(const Model& model, const std::vector<PatchParams>& params, const BonePose& pose,
                          const Eigen::VectorXd& skull_pc, const Eigen::VectorXd& jaw_pc,
                          const BoneFitOptions& options);

// The bones as unknowns of the skin's solve (ConstraintSet::bones), linearized about the
// bones posed from (skull_pc, jaw_pc): per sample the Jacobians of its bone point and
// direction by central differences in c (both turn with the triangle frame only through the
// bake offset and the direction), and the prior w_A prior_mm^2 |c|^2 of fit_bones.
BoneUnknowns bone_unknowns(const Model& model, const BonePose& pose, const Eigen::VectorXd& skull_pc,
                           const Eigen::VectorXd& jaw_pc, const BoneFitOptions& options);

// The skin and the bones in one Gauss-Newton solve (docs/design.md#bone-inference): `rounds`
// times, the bones posed from the coefficients as they stand and linearized there
// (bone_unknowns), `solve` run over them with `constraints` and those unknowns, and the
// coefficients it reports taken. Gives the bones posed from the last ones.
// A round after the first only re-linearizes the directions: on the default model's eval a
// second one moved the inferred bones and fill-ins by at most 0.011 mm (docs/quality.md#bones).
inline constexpr int kJointRounds = 1;
Result<BoneState> solve_with_bones(
    const Model& model, const BonePose& pose, const ConstraintSet& constraints, const BoneFitOptions& options,
    int rounds, Eigen::VectorXd* skull_pc, Eigen::VectorXd* jaw_pc,
    const std::function<Result<SolveReport>(const BoneState&, const ConstraintSet&)>& solve);

// The ALM parameters that reproduce `face` (#V, the model's topology) best, patch by patch
// (each patch's coefficients and rigid motion fitted alone): the skin of a scan, for fit_bones.
std::vector<PatchParams> params_of_face(const Model& model, const std::vector<Vec3>& face);

}  // namespace facesculpt
