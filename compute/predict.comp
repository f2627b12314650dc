#version 450
// Per patch (one workgroup each) at the current (push which = 0) or the trial (1) parameters:
// the predictions x = R (U + D alpha) + t of all its vertices, stored for the other kernels,
// and the energy of the terms that belong to the patch alone: its anatomical samples (E_A),
// the position and projection constraints on its vertices (E_P, E_M: a constraint counts once
// per patch that holds its vertex, as in the CPU reference) and its Tikhonov term.
// One partial sum per patch: partials[k]; patch 0's holds the bones' own terms too when the
// bones are unknowns.
#include "common.glsl"

layout(push_constant) uniform Push { uint which; } pc;

// The bones' own terms at the coefficients of `slot` (docs/design.md#bone-inference): the prior
// w_A prior_mm^2 |c|^2 and the released anchors' k0 + 2 g_a . dc + dc^T H_a dc, dc = c - c0.
float bone_energy(uint slot) {
  const uint nb = bone_count();
  float e = nb > 0u ? bone_float(BI_K0) : 0.0;
  for (uint i = 0; i < nb; ++i) {
    const float c = texelFetch(params_t, int(bone_param(slot, i))).x, dc = bone_delta(slot, i);
    float h = 0.0;
    for (uint i2 = 0; i2 < nb; ++i2) h += bone_float(BI_HA + i * NB + i2) * bone_delta(slot, i2);
    e += bone_float(BI_PRIOR) * c * c + dc * (2.0 * bone_float(BI_GA + i) + h);
  }
  return e;
}

void main() {
  const uint k = gl_WorkGroupID.x, lid = gl_LocalInvocationIndex;
  const uint slot = pc.which == kSlotCurrent ? st.cur : 1u - st.cur;
  const PatchState ps = load_patch(slot, k);
  const uvec4 info = patch_info[k];
  const mat4 VP = sp.view_projection;
  const float wa = sp.w_anatomy, wp = sp.w_position, wm = sp.w_projection;
  for (uint i = lid; i < info.y; i += LANES) {
    const uint e = info.x + i;
    const vec3 x = ps.R * shape_of(e, ps) + ps.t;
    const uint b = (slot * ENTRIES + e) * 3u;
    imageStore(xs_out, int(b), vec4(x.x));
    imageStore(xs_out, int(b + 1u), vec4(x.y));
    imageStore(xs_out, int(b + 2u), vec4(x.z));
  }
  float en = 0.0;
  for (uint j = info.z + lid; j < info.z + info.w; j += LANES) {
    const vec3 x = ps.R * shape_of(sample_info(j).x, ps) + ps.t;
    float d;
    vec3 nn;
    const vec3 r = anatomy_residual(j, slot, ps, x, d, nn);
    en += wa * sample_weight(j) * dot(r, r);
  }
  const uint t0 = terms[k], t1 = terms[k + 1u];
  for (uint q = t0 + lid; q < t1; q += LANES) {
    const uint local = terms[K + 1u + 2u * q], c = terms[K + 2u + 2u * q];
    const Constraint cs = constraints[c];
    const vec3 x = ps.R * shape_of(info.x + local, ps) + ps.t;
    // Both kinds computed, one kept: lavapipe would run both branches anyway. A mirrored
    // projection projects the mirror image (-x, y, z).
    const vec3 xp = (cs.vertex_kind & kMirrorBit) != 0u ? vec3(-x.x, x.y, x.z) : x;
    vec3 r0, r1;
    const vec2 dp = project(VP, xp, r0, r1) - vec2(cs.tx, cs.ty);
    const vec3 dx = x - vec3(cs.tx, cs.ty, cs.tz);
    const bool projection = (cs.vertex_kind & kProjectionBit) != 0u;
    // At or behind the camera (w <= 0) a projection is infinite energy, as on the CPU.
    const bool behind = projection && dot(vec4(xp, 1.0), vec4(VP[0][3], VP[1][3], VP[2][3], VP[3][3])) <= 0.0;
    en += behind ? uintBitsToFloat(0x7f800000u) : cs.weight * (projection ? wm * dot(dp, dp) : wp * dot(dx, dx));
  }
  float tik = 0.0;
  for (uint m = 0; m < M; ++m) tik += sp.w_tikhonov * inv_variance[k * M + m] * ps.alpha[m] * ps.alpha[m];
  en += lid == 0u ? tik : 0.0;
  if (k == 0u && lid == 0u) en += bone_energy(slot);  // once, in patch 0's partial (0 without bones)
  en = workgroup_sum(en);
  if (lid == 0u) partials[k] = en;
}
