#include "solver/scenarios.h"

#include <random>

namespace facesculpt {

EnergyWeights direct_weights() { return {10, 30, 0.8, 500, 1e-3}; }
EnergyWeights semantic_weights() { return {0, 20, 2.2, 1000, 1e-3}; }
EnergyWeights anatomical_weights() { return {0, 0, 0.85, 50, 1e-3}; }

std::vector<PositionTarget> drag_targets(const std::vector<Vec3>& X, int vertex, const Vec3& target, double inner,
                                         double outer, double hold_fraction, uint64_t seed) {
  std::vector<PositionTarget> t{{vertex, target, 1.0}};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  for (size_t v = 0; v < X.size(); ++v) {
    if (static_cast<int>(v) == vertex) continue;
    const double r = (X[v] - X[vertex]).norm();
    const double pick = u(rng);  // drawn for every vertex, so the set depends only on the seed
    if (r <= inner) continue;
    if (r < outer) {
      const double s = (r - inner) / (outer - inner);
      t.push_back({static_cast<int>(v), X[v], s * s * (3 - 2 * s)});  // smoothstep
    } else if (pick < hold_fraction) {
      t.push_back({static_cast<int>(v), X[v], 1.0});
    }
  }
  return t;
}

Result<Scenario> make_scenario(const Model& model, const std::string& name, uint64_t seed) {
  Scenario s;
  s.name = name;
  s.bones = rest_bones(model);
  const auto& X = model.mean_face;
  if (name == "direct") {
    auto it = model.landmarks.find("nose_tip");
    if (it == model.landmarks.end()) return fail("scenario direct: the model has no nose_tip landmark");
    s.constraints.positions = drag_targets(X, it->second, X[it->second] + Vec3(0, 0, 10), 15, 40, 0.05, seed);
    s.constraints.weights = direct_weights();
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
    s.constraints.weights = semantic_weights();
  } else if (name == "anatomical") {
    for (Vec3& v : s.bones.jaw) v += Vec3(0, 0, 5);
    s.constraints.weights = anatomical_weights();
  } else {
    return fail("unknown scenario '" + name + "' (direct, semantic, anatomical)");
  }
  return s;
}

}  // namespace facesculpt
