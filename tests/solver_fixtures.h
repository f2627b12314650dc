// Solver test data shared by the CPU and Vulkan suites: perturbed patch parameters, a
// constraint set with both position and projection targets, and the bones as unknowns.
#pragma once

#include <Eigen/Geometry>
#include <random>

#include "solver/bone_fit.h"
#include "solver/solver.h"

namespace facesculpt::testing {

// Random but plausible parameters: rotations of about `angle` rad, translations of about
// `shift` mm, alphas within a standard deviation.
inline std::vector<PatchParams> jittered_params(const Model& model, uint32_t seed, double angle = 0.05,
                                                double shift = 1.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  auto p = rest_params(model);
  for (size_t k = 0; k < p.size(); ++k) {
    Vec3 w(g(rng), g(rng), g(rng));
    p[k].R = Eigen::AngleAxisd(angle * w.norm(), w.normalized()).toRotationMatrix();
    p[k].t += shift * Vec3(g(rng), g(rng), g(rng));
    for (int m = 0; m < model.modes; ++m) p[k].alpha[m] = g(rng) * std::sqrt(model.patches[k].variance[m]);
  }
  return p;
}

// 40 position targets about 2 mm off the mean face, and 30 projection targets through a
// perspective camera `distance` mm in front of the face.
inline ConstraintSet mixed_constraints(const Model& model, uint32_t seed, double distance = 750) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> v(0, static_cast<int>(model.mean_face.size()) - 1);
  std::normal_distribution<double> g(0, 2);
  ConstraintSet c;
  for (int i = 0; i < 40; ++i) {
    const int k = v(rng);
    c.positions.push_back({k, model.mean_face[k] + Vec3(g(rng), g(rng), g(rng)), 0.5 + 0.01 * i});
  }
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  view(2, 3) = -distance;
  Eigen::Matrix4d proj = Eigen::Matrix4d::Zero();
  const double f = 3.0, near = 10, far = 2000;
  proj(0, 0) = f;
  proj(1, 1) = f;
  proj(2, 2) = -(far + near) / (far - near);
  proj(2, 3) = -2 * far * near / (far - near);
  proj(3, 2) = -1;
  c.view_projection = proj * view;
  for (int i = 0; i < 30; ++i) {
    const int k = v(rng);
    Eigen::Vector4d h = c.view_projection * model.mean_face[k].homogeneous();
    c.projections.push_back({k, h.head<2>() / h.w() + Eigen::Vector2d(0.003 * g(rng), 0.003 * g(rng)), 1.0});
  }
  return c;
}

// mixed_constraints with every third anatomical sample released to 0.25, as a drag's region does.
inline ConstraintSet released_constraints(const Model& model, uint32_t seed) {
  ConstraintSet c = mixed_constraints(model, seed);
  c.anatomy_scale.assign(model.samples.size(), 1.0);
  for (size_t j = 0; j < c.anatomy_scale.size(); j += 3) c.anatomy_scale[j] = 0.25;
  return c;
}

// The bones' coefficients as unknowns of `c` (at E_A's weight), about bones posed from the rest
// pose at skull mode 0 = 0.7 and jaw mode 1 = -0.4 standard deviations (which it returns).
inline BoneState with_bone_unknowns(const Model& model, ConstraintSet* c) {
  const BonePose pose = rest_pose(model);
  Eigen::VectorXd skull = Eigen::VectorXd::Zero(model.skull.variance.size()),
                  jaw = Eigen::VectorXd::Zero(model.jaw.variance.size());
  skull[0] = 0.7;
  jaw[1] = -0.4;
  BoneFitOptions fo;
  fo.anatomy = c->weights.anatomy;
  c->bones = bone_unknowns(model, pose, skull, jaw, fo);
  return posed_bones(model, pose, skull, jaw);
}

// Bone coefficients away from the c0 of `u` (its first one + 0.3, its last - 0.2).
inline Eigen::VectorXd off_c0(const BoneUnknowns& u) {
  Eigen::VectorXd at = u.c0;
  at[0] += 0.3;
  at[at.size() - 1] -= 0.2;
  return at;
}

}  // namespace facesculpt::testing
