#version 450
// With the bones as unknowns (docs/design.md#bone-inference), one invocation per anatomical
// sample j at the current parameters: its E_A rows scaled by s = sqrt(w_A w_j), written into
// the bones buffer for assemble_bones and bone_corner:
//   s Q       the patch's Jacobian columns (as assemble_diag takes them, N vec4s),
//   s J_c     the bones' columns, J_c = -(Pb_j + d Pn_j) (NB vec4s),
//   s r       the residual (one vec4).
#include "common.glsl"
#include "assembly.glsl"

void store4(uint v, vec3 x) {
  bones[4u * v] = x.x;
  bones[4u * v + 1u] = x.y;
  bones[4u * v + 2u] = x.z;
  bones[4u * v + 3u] = 0.0;
}

void main() {
  const uint j = gl_GlobalInvocationID.x;
  if (j >= S || !bones_active()) return;
  const uint cur = st.cur;
  const uvec4 si = sample_info(j);  // entry, patch
  const PatchState ps = load_patch(cur, si.y);
  float d;
  const vec3 r = anatomy_jacobian(j, cur, si.x, ps, load_x(cur, si.x), d);
  const float s = sqrt(sp.w_anatomy * sample_weight(j));
  const uint row = BW_ROWS4 + j * ROW4;
  [[unroll]] for (uint l = 0; l < N; ++l) store4(row + l, s * Q[l]);
  for (uint i = 0; i < NB; ++i) store4(row + N + i, -s * (bone_dpoint(j, i) + d * bone_dnormal(j, i)));
  store4(row + N + NB, s * r);
}
