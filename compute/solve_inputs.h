// What the host writes per solve, packed for the kernels (docs/design.md#vulkan): the
// constraint records, each patch's constraint terms, the bone targets of the anatomical
// samples, the settings block; and the patch parameters both ways. Pure CPU.
#pragma once

#include <cstdint>
#include <cstring>
#include <utility>
#include <vector>

#include "device_layout.h"
#include "shader_interface.h"
#include "solver/solver.h"

namespace facesculpt {

// One sample's bone point (w: the factor on its E_A weight) and bone-to-skin direction (w 0),
// on the current bones: sample_target[2j], [2j + 1] in common.glsl.
struct BoneTarget {
  float p[4], n[4];
};

// What the device holds of the per-solve inputs (a solve uploads only what changed), and the
// capacities of the buffers that grow with the constraints (in elements).
struct UploadedInputs {
  uint32_t constraint_capacity = 0, terms_capacity = 0;
  std::vector<gpu::Constraint> constraints;
  std::vector<uint32_t> terms;
  std::vector<BoneTarget> targets;
  std::vector<float> bone_inputs;  // the bones buffer's first floats
};

// Position targets, then projection targets (vertex_kind | gpu::kProjectionBit).
std::vector<gpu::Constraint> pack_constraints(const ConstraintSet& constraints);

// Per patch, the constraints on its vertices: K + 1 offsets, then (local entry, constraint)
// pairs patch by patch. A kind whose weight is 0 has no terms (as the CPU reference).
std::vector<uint32_t> pack_terms(const DeviceLayout& layout, const std::vector<gpu::Constraint>& records,
                                 const EnergyWeights& weights);

// S targets in device sample order, from every sample's bone point and direction
// (samples_on_bones, model order).
std::vector<BoneTarget> pack_bone_targets(const DeviceLayout& layout, const Model& model,
                                          const std::vector<Vec3>& points, const std::vector<Vec3>& directions,
                                          const ConstraintSet& constraints);

// The bones buffer's per-solve part (DeviceLayout::bone_input_floats()): with the bones as
// unknowns the header (1, prior, k0, 0), c0, the released anchors' g and H (row-major) with the
// skin `start`, and per device sample j and coefficient i the vec4s Pb_j[:, i], Pn_j[:, i];
// without, the header alone, all 0. `points`, `directions`: as pack_bone_targets', at c0.
std::vector<float> pack_bone_inputs(const DeviceLayout& layout, const Model& model, const std::vector<Vec3>& points,
                                    const std::vector<Vec3>& directions, const ConstraintSet& constraints,
                                    const std::vector<PatchParams>& start);

// The settings block of a solve with `constraint_count` records.
gpu::SolveSettings pack_settings(const ConstraintSet& constraints, const SolveOptions& options,
                                 uint32_t constraint_count);

// K x PS floats: R row-major, t, alpha.
std::vector<float> pack_params(const DeviceLayout& layout, const std::vector<PatchParams>& params);
std::vector<PatchParams> unpack_params(const DeviceLayout& layout, const float* packed);

// The residual rows the CPU reference would have (SolveReport::residuals).
uint64_t residual_rows(const DeviceLayout& layout, const ConstraintSet& constraints);

// The runs [begin, end) of elements of `next` that differ from `cache` or lie beyond it: what
// a solve uploads.
template <class T>
std::vector<std::pair<size_t, size_t>> changed_runs(const std::vector<T>& next, const std::vector<T>& cache) {
  std::vector<std::pair<size_t, size_t>> runs;
  for (size_t i = 0; i < next.size(); ++i) {
    if (i < cache.size() && std::memcmp(&cache[i], &next[i], sizeof(T)) == 0) continue;
    if (!runs.empty() && runs.back().second == i) ++runs.back().second;
    else runs.push_back({i, i + 1});
  }
  return runs;
}

}  // namespace facesculpt
