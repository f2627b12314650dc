#include "solver/solver.h"

#include <cmath>

#include "model/bone_frame.h"

namespace facesculpt {

BoneState rest_bones(const Model& model) { return {model.skull.mean, model.jaw.mean}; }

void samples_on_bones(const Model& model, const BoneState& bones, std::vector<Vec3>* points,
                      std::vector<Vec3>* directions) {
  points->resize(model.samples.size());
  directions->resize(model.samples.size());
  for (size_t j = 0; j < model.samples.size(); ++j) {
    const AnatomicalSample& a = model.samples[j];
    sample_on_bone(a, a.bone == 0 ? model.skull : model.jaw, a.bone == 0 ? bones.skull : bones.jaw, &(*points)[j],
                   &(*directions)[j]);
  }
}

std::vector<PatchParams> rest_params(const Model& model) {
  std::vector<PatchParams> p(model.patches.size());
  for (size_t k = 0; k < p.size(); ++k) {
    p[k].t = model.patches[k].centroid;
    p[k].alpha = Eigen::VectorXd::Zero(model.modes);
  }
  return p;
}

Status validate_constraints(const Model& model, const BoneState& bones, const ConstraintSet& c) {
  const int nv = static_cast<int>(model.mean_face.size());
  auto finite = [](const auto& v) { return v.allFinite(); };
  if (c.positions.empty() && c.projections.empty() && c.weights.anatomy <= 0)
    return fail("constraints: the set is empty (no position or projection target, no anatomy)");
  // Position and projection targets share their checks.
  auto check = [&](const auto& targets, const char* kind) -> Status {
    for (size_t i = 0; i < targets.size(); ++i) {
      const auto& t = targets[i];
      const std::string where = std::string("constraints: ") + kind + " target " + std::to_string(i);
      if (t.vertex < 0 || t.vertex >= nv)
        return fail(where + ": vertex " + std::to_string(t.vertex) + " out of range (model has " + std::to_string(nv) +
                    ")");
      if (!finite(t.target) || !std::isfinite(t.weight)) return fail(where + ": NaN or Inf");
      if (t.weight < 0) return fail(where + ": negative weight");
    }
    return Ok{};
  };
  if (auto st = check(c.positions, "position"); !st) return st;
  if (auto st = check(c.projections, "projection"); !st) return st;
  if (!c.projections.empty() && !finite(c.view_projection)) return fail("constraints: view-projection has NaN or Inf");
  if (!c.anatomy_scale.empty()) {
    if (c.anatomy_scale.size() != model.samples.size())
      return fail("constraints: anatomy_scale has " + std::to_string(c.anatomy_scale.size()) + " entries, the model " +
                  std::to_string(model.samples.size()) + " samples");
    for (size_t j = 0; j < c.anatomy_scale.size(); ++j)
      if (!(c.anatomy_scale[j] >= 0 && c.anatomy_scale[j] <= 1))
        return fail("constraints: anatomy_scale " + std::to_string(j) + " is not in [0, 1]");
  }
  const EnergyWeights& w = c.weights;
  for (double x : {w.projection, w.position, w.overlap, w.anatomy, w.tikhonov})
    if (!std::isfinite(x) || x < 0) return fail("constraints: energy weights must be finite and non-negative");
  if (bones.skull.size() != model.skull.mean.size() || bones.jaw.size() != model.jaw.mean.size())
    return fail("constraints: bone state does not match the model's bones");
  for (const auto* V : {&bones.skull, &bones.jaw})
    for (const Vec3& v : *V)
      if (!finite(v)) return fail("constraints: bone positions have NaN or Inf");
  const BoneUnknowns& u = c.bones;
  if (u.count() > 0) {
    const Eigen::Index rows = 3 * Eigen::Index(model.samples.size());
    if (u.count() != Eigen::Index(model.skull.variance.size() + model.jaw.variance.size()))
      return fail("constraints: bone unknowns: " + std::to_string(u.count()) +
                  " coefficients, the model's bones have " +
                  std::to_string(model.skull.variance.size() + model.jaw.variance.size()));
    if (u.point.rows() != rows || u.normal.rows() != rows || u.point.cols() != u.count() ||
        u.normal.cols() != u.count())
      return fail("constraints: bone unknowns: the point and normal Jacobians must be 3S x C");
    if (!finite(u.c0) || !finite(u.point) || !finite(u.normal))
      return fail("constraints: bone unknowns have NaN or Inf");
    if (!(u.prior > 0) || !std::isfinite(u.prior)) return fail("constraints: bone unknowns need a finite prior > 0");
  }
  return Ok{};
}

Status validate_fixed_bones(const char* backend, const Model& model, const BoneState& bones, const ConstraintSet& c) {
  if (c.bones.count() > 0)
    return fail(std::string(backend) +
                ": this backend keeps the bones fixed; bones as unknowns need the cpu or vulkan backend");
  return validate_constraints(model, bones, c);
}

std::vector<Vec3> blend(const Model& model, const std::vector<PatchParams>& params) {
  std::vector<Vec3> out(model.mean_face.size(), Vec3::Zero());
  for (size_t k = 0; k < model.patches.size(); ++k) {
    const Patch& p = model.patches[k];
    const PatchParams& q = params[k];
    for (size_t i = 0; i < p.vertices.size(); ++i) {
      Vec3 u = p.mean.row(i).transpose() + p.modes.middleRows(3 * i, 3) * q.alpha;
      out[p.vertices[i]] += p.weight[i] * (q.R * u + q.t);
    }
  }
  return out;
}

}  // namespace facesculpt
