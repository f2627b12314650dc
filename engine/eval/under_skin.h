// Which bone vertices lie under the skin, and how many of them still do after an edit: the
// measure of "no bone through the skin" (docs/quality.md#sequences), by the face's generalized
// winding number.
#pragma once

#include <vector>

#include "eval/winding_number.h"
#include "solver/solver.h"

namespace facesculpt {

// The indices of each bone's vertices with w > 1/2 for the face `w` is set to: skull into #S,
// jaw into #J positions. Where the face is open (the neck, the skull's back beyond the crop) the
// bones are outside from the start; taken at rest, these are the vertices an edit may not push
// through.
struct UnderSkin {
  std::vector<int> skull, jaw;
  size_t size() const { return skull.size() + jaw.size(); }
};
UnderSkin under_skin(const WindingNumber& w, const BoneState& bones);

// The share of `under` (indices into the bones' vertices) that is under the skin for `bones` and
// the face `w` is set to now; 1 when `under` is empty. `threads` >= 1 workers.
double share_under_skin(const WindingNumber& w, const UnderSkin& under, const BoneState& bones, int threads = 1);

}  // namespace facesculpt
