#include "solve_inputs.h"

#include <algorithm>

#include "solver/alm_problem.h"

namespace facesculpt {

std::vector<gpu::Constraint> pack_constraints(const ConstraintSet& c) {
  std::vector<gpu::Constraint> records;
  records.reserve(c.positions.size() + c.projections.size());
  for (const auto& t : c.positions)
    records.push_back(
        {float(t.target.x()), float(t.target.y()), float(t.target.z()), float(t.weight), uint32_t(t.vertex)});
  for (const auto& t : c.projections)
    records.push_back({float(t.target.x()), float(t.target.y()), 0.0f, float(t.weight),
                       uint32_t(t.vertex) | gpu::kProjectionBit | (t.mirrored ? gpu::kMirrorBit : 0u)});
  return records;
}

std::vector<uint32_t> pack_terms(const DeviceLayout& L, const std::vector<gpu::Constraint>& records,
                                 const EnergyWeights& w) {
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> per_patch(L.K);
  for (uint32_t i = 0; i < records.size(); ++i) {
    const bool projection = records[i].vertex_kind & gpu::kProjectionBit;
    if ((projection ? w.projection : w.position) <= 0) continue;
    L.for_each_owner(records[i].vertex_kind & gpu::kVertexMask, [&](uint32_t k, uint32_t local) {
      per_patch[k].push_back({local, i});
    });
  }
  std::vector<uint32_t> terms(L.K + 1, 0);
  for (uint32_t k = 0; k < L.K; ++k) terms[k + 1] = terms[k] + uint32_t(per_patch[k].size());
  for (const auto& list : per_patch)
    for (auto [local, i] : list) terms.insert(terms.end(), {local, i});
  return terms;
}

std::vector<BoneTarget> pack_bone_targets(const DeviceLayout& L, const Model& model, const std::vector<Vec3>& points,
                                          const std::vector<Vec3>& directions, const ConstraintSet& c) {
  std::vector<BoneTarget> targets(L.S);
  for (uint32_t j = 0; j < L.S; ++j) {
    const int i = L.sample_order[j];
    const AnatomicalSample& a = model.samples[i];
    const Vec3 &p = points[i], &n = directions[i];
    const double scale = (c.anatomy_scale.empty() ? 1.0 : c.anatomy_scale[i]) * a.weight;
    targets[j] = {{float(p.x()), float(p.y()), float(p.z()), float(scale)},
                  {float(n.x()), float(n.y()), float(n.z()), 0}};
  }
  return targets;
}

std::vector<float> pack_bone_inputs(const DeviceLayout& L, const Model& model, const std::vector<Vec3>& points,
                                    const std::vector<Vec3>& directions, const ConstraintSet& c,
                                    const std::vector<PatchParams>& start) {
  const BoneUnknowns& u = c.bones;
  if (u.count() == 0) return std::vector<float>(4, 0.0f);
  const ReleasedAnchors anchors = released_anchors(model, c, points, directions, start);
  const uint32_t NB = L.NB;
  std::vector<float> out(L.bone_input_floats(), 0.0f);
  out[0] = 1;
  out[1] = float(u.prior);
  out[2] = float(anchors.k0);
  for (uint32_t i = 0; i < NB; ++i) {
    out[4 + i] = float(u.c0[i]);
    out[4 + NB + i] = float(anchors.g[i]);
    for (uint32_t i2 = 0; i2 < NB; ++i2) out[4 + 2 * NB + i * NB + i2] = float(anchors.H(i, i2));
  }
  float* jac = out.data() + L.bone_jacobian_offset();
  for (uint32_t j = 0; j < L.S; ++j) {
    const int s = L.sample_order[j];
    for (uint32_t i = 0; i < NB; ++i)
      for (int r = 0; r < 3; ++r) {
        jac[8 * (j * NB + i) + r] = float(u.point(3 * s + r, i));
        jac[8 * (j * NB + i) + 4 + r] = float(u.normal(3 * s + r, i));
      }
  }
  return out;
}

static_assert(gpu::kConvergedMu == float(LevenbergOptions::kConvergedMu), "one convergence rule for both backends");

gpu::SolveSettings pack_settings(const ConstraintSet& c, const SolveOptions& opt, uint32_t constraint_count) {
  gpu::SolveSettings s{};
  for (int i = 0; i < 16; ++i) s.view_projection.m[i] = float(c.view_projection(i % 4, i / 4));
  const EnergyWeights& w = c.weights;
  s.w_projection = float(w.projection);
  s.w_position = float(w.position);
  s.w_overlap = float(w.overlap);
  s.w_anatomy = float(w.anatomy);
  s.w_tikhonov = float(w.tikhonov);
  // A float32 energy resolves relative changes of about 1e-5 (overlap residuals of 0.01 mm
  // on coordinates of 100 mm), so smaller decreases are stopped on, and rises that small are
  // taken for convergence rather than retried with more damping.
  s.rel_tol = float(std::max(opt.relative_tolerance, 1e-5));
  s.abs_tol = float(opt.absolute_tolerance);
  // Float32 CG cannot reach a relative residual much below 1e-6; a tighter request only
  // spends iterations on rounding noise.
  s.pcg_tol = float(std::max(opt.pcg_tolerance, 1e-5));
  s.num_constraints = constraint_count;
  s.max_gn = uint32_t(std::max(opt.max_iterations, 1));
  s.max_pcg = uint32_t(std::max(opt.max_pcg_iterations, 1));
  const LevenbergOptions& lm = opt.levenberg;
  s.lm_initial_mu = float(lm.initial_mu);
  s.lm_decrease = float(lm.decrease);
  s.lm_increase = float(lm.increase);
  s.lm_min_mu = float(lm.min_mu);
  s.lm_max_rejections = uint32_t(std::max(lm.max_rejections, 1));
  return s;
}

std::vector<float> pack_params(const DeviceLayout& L, const std::vector<PatchParams>& params) {
  std::vector<float> out(size_t(L.K) * L.PS, 0.0f);
  for (uint32_t k = 0; k < L.K; ++k) {
    float* q = out.data() + size_t(k) * L.PS;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) q[3 * r + c] = float(params[k].R(r, c));
    for (int i = 0; i < 3; ++i) q[9 + i] = float(params[k].t[i]);
    for (uint32_t m = 0; m < L.M; ++m) q[12 + m] = float(params[k].alpha[m]);
  }
  return out;
}

std::vector<PatchParams> unpack_params(const DeviceLayout& L, const float* packed) {
  std::vector<PatchParams> out(L.K);
  for (uint32_t k = 0; k < L.K; ++k) {
    const float* p = packed + size_t(k) * L.PS;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) out[k].R(r, c) = p[3 * r + c];
    out[k].t = Vec3(p[9], p[10], p[11]);
    out[k].alpha.resize(L.M);
    for (uint32_t m = 0; m < L.M; ++m) out[k].alpha[m] = p[12 + m];
  }
  return out;
}

uint64_t residual_rows(const DeviceLayout& L, const ConstraintSet& c) {
  const EnergyWeights& w = c.weights;
  uint64_t rows = (w.overlap > 0 ? L.overlap_rows : 0) + (w.anatomy > 0 ? 3ull * L.S : 0) +
                  (w.tikhonov > 0 ? uint64_t(L.K) * L.M : 0);
  if (w.position > 0)
    for (const auto& t : c.positions) rows += 3ull * L.owner_count(t.vertex);
  if (w.projection > 0)
    for (const auto& t : c.projections) rows += 2ull * L.owner_count(t.vertex);
  return rows;
}

}  // namespace facesculpt
