#version 450
// The trial parameters in the other slot from the PCG's step dx (one invocation per patch):
//   R' = exp([dtheta]x) R, t' = t + dt, alpha' = alpha + dalpha; with the bones as unknowns
//   also c' = c + dc (invocation 0).
#include "common.glsl"

void main() {
  const uint k = gl_GlobalInvocationID.x;
  if (k >= K || st.done != 0u) return;
  const uint cur = st.cur;
  const uint src = param_base(cur, k), dst = param_base(1u - cur, k), dx = k * NP;  // x is first in Cg
  const vec3 th = vec3(cg[dx], cg[dx + 1u], cg[dx + 2u]);
  const float angle = length(th);
  mat3 E = mat3(1.0);
  if (angle > 0.0) {  // Rodrigues: E = cos I + sin [a]x + (1 - cos) a a^T
    const vec3 a = th / angle;
    const float c = cos(angle), s = sin(angle);
    // GLSL matrices are column-major: E[col][row].
    E = c * mat3(1.0) + (1.0 - c) * outerProduct(a, a) + s * mat3(0, a.z, -a.y, -a.z, 0, a.x, a.y, -a.x, 0);
  }
  mat3 R;  // from row-major storage
  for (uint r = 0; r < 3u; ++r)
    for (uint c = 0; c < 3u; ++c) R[c][r] = params[src + 3u * r + c];
  const mat3 Rn = E * R;
  for (uint r = 0; r < 3u; ++r)
    for (uint c = 0; c < 3u; ++c) params[dst + 3u * r + c] = Rn[c][r];
  for (uint i = 0; i < 3u; ++i) params[dst + 9u + i] = params[src + 9u + i] + cg[dx + 3u + i];
  for (uint m = 0; m < M; ++m) params[dst + 12u + m] = params[src + 12u + m] + cg[dx + 6u + m];
  for (uint i = 0; i < (k == 0u ? bone_count() : 0u); ++i)
    params[bone_param(1u - cur, i)] = params[bone_param(cur, i)] + cg[CG_BONES + i];
}
