#include "bench/scenarios.h"

#include <random>

#include "editor/edit_mode.h"
#include "editor/region.h"
#include "solver/bone_fit.h"

namespace facesculpt {

Result<Scenario> make_scenario(const Model& model, const std::string& name, uint64_t seed) {
  Scenario s;
  s.name = name;
  s.bones = rest_bones(model);
  const auto& X = model.mean_face;
  if (name == "direct") {
    auto it = model.landmarks.find("nose_tip");
    if (it == model.landmarks.end()) return fail("scenario direct: the model has no nose_tip landmark");
    s.constraints.positions = drag_targets(X, it->second, X[it->second] + Vec3(0, 0, 10), 15, 40, 0.05, seed);
    s.constraints.weights = mode_weights(EditMode::kDirect);
  } else if (name == "semantic") {
    const SemanticDirection* age = nullptr;
    for (const auto& d : model.semantics)
      if (d.name == "age") age = &d;
    if (!age) return fail("scenario semantic: the model has no age direction");
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    for (size_t v = 0; v < X.size(); ++v)
      if (u(rng) < 0.05) s.constraints.positions.push_back({static_cast<int>(v), X[v] + 20 * age->face[v], 1.0});
    for (size_t v = 0; v < s.bones.skull.size(); ++v) s.bones.skull[v] += 20 * age->skull[v];
    for (size_t v = 0; v < s.bones.jaw.size(); ++v) s.bones.jaw[v] += 20 * age->jaw[v];
    s.constraints.weights = mode_weights(EditMode::kSemantic);
  } else if (name == "anatomical") {
    for (Vec3& v : s.bones.jaw) v += Vec3(0, 0, 5);
    s.constraints.weights = mode_weights(EditMode::kAnatomical);
  } else if (name == "bones") {
    auto it = model.landmarks.find("pogonion");
    if (it == model.landmarks.end()) return fail("scenario bones: the model has no pogonion landmark");
    s.constraints.positions = drag_targets(X, it->second, X[it->second] + Vec3(0, 0, 6), 15, 40, 0.05, seed);
    s.constraints.weights = mode_weights(EditMode::kDirect);
    BoneFitOptions fo;
    fo.anatomy = s.constraints.weights.anatomy;
    s.constraints.bones = bone_unknowns(model, rest_pose(model), Eigen::VectorXd::Zero(model.skull.variance.size()),
                                        Eigen::VectorXd::Zero(model.jaw.variance.size()), fo);
  } else {
    return fail("unknown scenario '" + name + "' (direct, semantic, anatomical, bones)");
  }
  return s;
}

}  // namespace facesculpt
