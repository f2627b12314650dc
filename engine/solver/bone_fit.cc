#include "solver/bone_fit.h"

#include <cmath>

#include "model/bone_frame.h"
#include "model/model_builder.h"

namespace facesculpt {
namespace {

// Bone vertex v posed from its base: base + sum_k c_k sqrt(var_k) mode_k, then, for the jaw
// (`jaw` not null), its rigid pose.
Vec3 posed_vertex(const BoneModel& m, const std::vector<Vec3>& base, int v, const Eigen::VectorXd& c,
                  const BonePose* jaw) {
  Vec3 x = base[v];
  for (Eigen::Index k = 0; k < c.size(); ++k)
    if (c[k] != 0) x += c[k] * std::sqrt(m.variance[k]) * m.modes.block<3, 1>(3 * v, k);
  return jaw ? Vec3(jaw->jaw_rotation * (x - jaw->jaw_pivot) + jaw->jaw_pivot + jaw->jaw_translation) : x;
}

// The fit's energy terms as one residual vector: per sample sqrt(w a_j) anatomy_residual (the
// solver's own E_A residual, at full weight) with the skin fixed, then sqrt(w) prior_mm c. Only
// the bone vertices under a sample are posed for each c: a few thousand of the bones' ~15,000.
class BoneResiduals {
 public:
  BoneResiduals(const Model& model, const std::vector<PatchParams>& params, const BonePose& pose,
                const BoneFitOptions& o)
      : model_(model), params_(params), pose_(pose), s_(std::sqrt(o.anatomy)), prior_(s_ * o.prior_mm) {
    bones_ = {pose.skull_base, pose.jaw_base};
    std::vector<char> seen_skull(bones_.skull.size(), 0), seen_jaw(bones_.jaw.size(), 0);
    for (const AnatomicalSample& a : model.samples) {
      x_.push_back(patch_prediction(model.patches[a.patch], a.local, params[a.patch]));
      const BoneModel& bone = a.bone == 0 ? model.skull : model.jaw;
      auto& seen = a.bone == 0 ? seen_skull : seen_jaw;
      auto& used = a.bone == 0 ? used_skull_ : used_jaw_;
      const Triangle& t = bone.triangles[a.triangle];
      for (int v : {t.a, t.b, t.c})
        if (!seen[v]) seen[v] = 1, used.push_back(v);
    }
  }
  Eigen::VectorXd operator()(const Eigen::VectorXd& c) {
    const Eigen::Index ks = model_.skull.variance.size();
    const Eigen::VectorXd cs = c.head(ks), cj = c.tail(c.size() - ks);
    for (int v : used_skull_) bones_.skull[v] = posed_vertex(model_.skull, pose_.skull_base, v, cs, nullptr);
    for (int v : used_jaw_) bones_.jaw[v] = posed_vertex(model_.jaw, pose_.jaw_base, v, cj, &pose_);
    const size_t n = model_.samples.size();
    Eigen::VectorXd r(3 * n + c.size());
    for (size_t j = 0; j < n; ++j) {
      const AnatomicalSample& a = model_.samples[j];
      Vec3 b, dir;
      sample_on_bone(a, a.bone == 0 ? model_.skull : model_.jaw, a.bone == 0 ? bones_.skull : bones_.jaw, &b, &dir);
      r.segment<3>(3 * j) = s_ * std::sqrt(a.weight) * anatomy_residual(a, x_[j], b, dir, params_[a.patch].alpha);
    }
    r.tail(c.size()) = prior_ * c;
    return r;
  }

 private:
  const Model& model_;
  const std::vector<PatchParams>& params_;
  const BonePose& pose_;
  const double s_, prior_;
  std::vector<Vec3> x_;  // per sample: its patch's prediction of its vertex
  std::vector<int> used_skull_, used_jaw_;
  BoneState bones_;  // posed at the used vertices only
};

}  // namespace

BonePose rest_pose(const Model& model) {
  BonePose p;
  p.skull_base = model.skull.mean;
  p.jaw_base = model.jaw.mean;
  p.jaw_pivot = model.jaw.pivot;
  return p;
}

BoneState posed_bones(const Model& model, const BonePose& pose, const Eigen::VectorXd& skull_pc,
                      const Eigen::VectorXd& jaw_pc) {
  BoneState b{std::vector<Vec3>(pose.skull_base.size()), std::vector<Vec3>(pose.jaw_base.size())};
  for (size_t v = 0; v < b.skull.size(); ++v)
    b.skull[v] = posed_vertex(model.skull, pose.skull_base, int(v), skull_pc, nullptr);
  for (size_t v = 0; v < b.jaw.size(); ++v) b.jaw[v] = posed_vertex(model.jaw, pose.jaw_base, int(v), jaw_pc, &pose);
  return b;
}

Result<BoneFit> fit_bones(const Model& model, const std::vector<PatchParams>& params, const BonePose& pose,
                          const Eigen::VectorXd& skull_pc, const Eigen::VectorXd& jaw_pc, const BoneFitOptions& o) {
  if (skull_pc.size() != model.skull.variance.size() || jaw_pc.size() != model.jaw.variance.size())
    return fail("bone fit: coefficient counts " + std::to_string(skull_pc.size()) + " and " +
                std::to_string(jaw_pc.size()) + " do not match the model's bones");
  if (params.size() != model.patches.size()) return fail("bone fit: parameters for another model");
  if (!(o.anatomy > 0) || !(o.prior_mm > 0) || !std::isfinite(o.anatomy) || !std::isfinite(o.prior_mm))
    return fail("bone fit: the anatomy weight and prior_mm must be finite and > 0");
  BoneResiduals residuals(model, params, pose, o);
  Eigen::VectorXd c(skull_pc.size() + jaw_pc.size());
  c << skull_pc, jaw_pc;
  Eigen::VectorXd r = residuals(c);
  BoneFit fit;
  fit.energy_before = r.squaredNorm();
  if (!std::isfinite(fit.energy_before)) return fail("bone fit: the anatomical energy is not finite");
  double energy = fit.energy_before;
  constexpr double kStep = 1e-4;  // standard deviations: the directions are smooth in c
  for (int it = 0; it < o.iterations; ++it) {
    Eigen::MatrixXd J(r.size(), c.size());
    for (Eigen::Index k = 0; k < c.size(); ++k) {
      Eigen::VectorXd up = c, down = c;
      up[k] += kStep;
      down[k] -= kStep;
      J.col(k) = (residuals(up) - residuals(down)) / (2 * kStep);
    }
    // (J^T J) dc = -J^T r, then halved until the energy falls.
    const Eigen::VectorXd dc = (J.transpose() * J).ldlt().solve(-J.transpose() * r);
    bool accepted = false;
    for (double s = 1; s > 1e-3 && !accepted; s /= 2) {
      const Eigen::VectorXd next = c + s * dc;
      const Eigen::VectorXd rn = residuals(next);
      if (rn.squaredNorm() < energy) {
        c = next;
        r = rn;
        energy = rn.squaredNorm();
        accepted = true;
      }
    }
    ++fit.iterations;
    if (!accepted || dc.norm() < 1e-6) break;
  }
  fit.energy_after = energy;
  fit.skull_pc = c.head(skull_pc.size());
  fit.jaw_pc = c.tail(jaw_pc.size());
  return fit;
}

BoneUnknowns bone_unknowns(const Model& model, const BonePose& pose, const Eigen::VectorXd& skull_pc,
                           const Eigen::VectorXd& jaw_pc, const BoneFitOptions& o) {
  const Eigen::Index ks = skull_pc.size(), C = ks + jaw_pc.size(), S = Eigen::Index(model.samples.size());
  BoneUnknowns u;
  u.c0.resize(C);
  u.c0 << skull_pc, jaw_pc;
  u.prior = o.anatomy * o.prior_mm * o.prior_mm;
  u.point.setZero(3 * S, C);
  u.normal.setZero(3 * S, C);
  constexpr double kStep = 1e-4;  // standard deviations, as fit_bones
  for (Eigen::Index j = 0; j < S; ++j) {
    const AnatomicalSample& a = model.samples[j];
    const bool skull = a.bone == 0;
    const BoneModel& bone = skull ? model.skull : model.jaw;
    const std::vector<Vec3>& base = skull ? pose.skull_base : pose.jaw_base;
    const Triangle& t = bone.triangles[a.triangle];
    const Eigen::VectorXd& c = skull ? skull_pc : jaw_pc;
    const Eigen::Index first = skull ? 0 : ks;
    // The sample's point and direction on its triangle posed from coefficients e.
    auto at = [&](const Eigen::VectorXd& e, Vec3* point, Vec3* dir) {
      const BonePose* jaw = skull ? nullptr : &pose;
      sample_on_triangle(a, bone, posed_vertex(bone, base, t.a, e, jaw), posed_vertex(bone, base, t.b, e, jaw),
                         posed_vertex(bone, base, t.c, e, jaw), point, dir);
    };
    for (Eigen::Index k = 0; k < c.size(); ++k) {
      Eigen::VectorXd up = c, down = c;
      up[k] += kStep;
      down[k] -= kStep;
      Vec3 pu, du, pd, dd;
      at(up, &pu, &du);
      at(down, &pd, &dd);
      u.point.block<3, 1>(3 * j, first + k) = (pu - pd) / (2 * kStep);
      u.normal.block<3, 1>(3 * j, first + k) = (du - dd) / (2 * kStep);
    }
  }
  return u;
}

Result<BoneState> solve_with_bones(
    const Model& model, const BonePose& pose, const ConstraintSet& constraints, const BoneFitOptions& options,
    int rounds, Eigen::VectorXd* skull_pc, Eigen::VectorXd* jaw_pc,
    const std::function<Result<SolveReport>(const BoneState&, const ConstraintSet&)>& solve) {
  ConstraintSet joint = constraints;
  for (int round = 0; round < rounds; ++round) {
    joint.bones = bone_unknowns(model, pose, *skull_pc, *jaw_pc, options);
    auto rep = solve(posed_bones(model, pose, *skull_pc, *jaw_pc), joint);
    if (!rep) return rep;
    if (rep->bone_coefficients.size() != skull_pc->size() + jaw_pc->size())
      return fail("bones with the skin: the solve gave no bone coefficients (its backend keeps the bones fixed)");
    *skull_pc = rep->bone_coefficients.head(skull_pc->size());
    *jaw_pc = rep->bone_coefficients.tail(jaw_pc->size());
  }
  return posed_bones(model, pose, *skull_pc, *jaw_pc);
}

std::vector<PatchParams> params_of_face(const Model& model, const std::vector<Vec3>& face) {
  std::vector<PatchParams> out(model.patches.size());
  for (size_t k = 0; k < out.size(); ++k) {
    Vec3 t;
    out[k].alpha = patch_fit(model.patches[k], face, &out[k].R, &t);
    out[k].t = out[k].R * model.patches[k].centroid + t;  // x = R (c + U + D alpha) + t = R (U + D alpha) + t'
  }
  return out;
}

}  // namespace facesculpt
