// The three editing modes of the paper (§4) and the energy weights each solves with
// (docs/design.md#weights, paper Table 2).
#pragma once

#include <string>

#include "result.h"
#include "solver/solver.h"

namespace facesculpt {

enum class EditMode { kDirect, kSemantic, kAnatomical };

const char* mode_name(EditMode mode);  // "direct", "semantic", "anatomical"
Result<EditMode> parse_mode(const std::string& name);

// lambda_M, lambda_P, lambda_O, lambda_A per mode: direct 10/30/0.8/500, semantic 0/20/2.2/1000,
// anatomical 0/0/0.85/50; Tikhonov 1e-3 in every mode.
EnergyWeights mode_weights(EditMode mode);

}  // namespace facesculpt
