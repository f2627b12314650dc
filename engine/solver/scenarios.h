// The benchmark's edits (issue 4), each from the mean face with the paper's weights for its
// mode (SPEC 5): a direct drag, a semantic slider, an anatomical bone move.
#pragma once

#include <string>
#include <vector>

#include "solver/solver.h"

namespace facesculpt {

struct Scenario {
  std::string name;
  BoneState bones;
  ConstraintSet constraints;
};

EnergyWeights direct_weights();      // E_M 10, E_P 30, E_O 0.8, E_A 500
EnergyWeights semantic_weights();    // E_P 20, E_O 2.2, E_A 1000
EnergyWeights anatomical_weights();  // E_O 0.85, E_A 50

// Position targets of a direct drag of `vertex` to `target` from face `X` (#V): the vertex
// itself, and its region of influence: free within `inner` mm, held with a weight rising
// smoothly from 0 to 1 between `inner` and `outer`, and beyond `outer` a random `hold_fraction`
// of the vertices held where they are (seeded).
std::vector<PositionTarget> drag_targets(const std::vector<Vec3>& X, int vertex, const Vec3& target, double inner,
                                         double outer, double hold_fraction, uint64_t seed);

// "direct": nose_tip 10 mm forward (+Z), region 15 / 40 mm, 5% held outside.
// "semantic": age +20 years globally, a random 5% of the vertices as targets, bones moved by
// the bone differentials. "anatomical": the jaw 5 mm forward; E_A and E_O only.
Result<Scenario> make_scenario(const Model& model, const std::string& name, uint64_t seed = 1);

}  // namespace facesculpt
