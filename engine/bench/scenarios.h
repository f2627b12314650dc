// The benchmark's edits (docs/performance.md), each from the mean face with the weights of its
// mode (docs/design.md#weights, paper Table 2): a direct drag, a semantic slider, an anatomical
// bone move.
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

// "direct": nose_tip 10 mm forward (+Z), region 15 / 40 mm, 5% held outside.
// "semantic": age +20 years globally, a random 5% of the vertices as targets, bones moved by
// the bone differentials. "anatomical": the jaw 5 mm forward; E_A and E_O only. "bones": the
// chin (pogonion) 6 mm forward, region 15 / 40 mm, with the skull's and jaw's PCA coefficients
// as unknowns of the solve (docs/design.md#bone-inference), from the mean bones.
Result<Scenario> make_scenario(const Model& model, const std::string& name, uint64_t seed = 1);

}  // namespace facesculpt
