#version 450
// Gauss-Newton normal equations at the current parameters, neighbour part: one workgroup per
// pair of patches (a, b), a < b, sharing vertices:
//   H_ab = -w_O sum over the shared vertices P_a^T P_b,
// stored at block (a, b) and, transposed, at (b, a), so that the PCG's block rows need no
// transposes.
#include "common.glsl"
#include "assembly.glsl"

vec3 Qb[N];

void main() {
  const uint p = gl_WorkGroupID.x, lid = gl_LocalInvocationIndex;
  const uint cur = st.cur;
  const uvec4 info = pair_info[p];
  const PatchState pa = load_patch(cur, info.x), pb = load_patch(cur, info.y);
  clear_acc();
  for (uint i = lid; i < info.w; i += LANES) {
    const uvec2 s = pair_shared(info.z + i);
    jacobian(s.y, load_x(cur, s.y) - pb.t, pb.R);
    [[unroll]] for (uint j = 0; j < N; ++j) Qb[j] = Q[j];
    jacobian(s.x, load_x(cur, s.x) - pa.t, pa.R);
    [[unroll]] for (uint j = 0; j < N; ++j)
      [[unroll]] for (uint k = 0; k < N; ++k) acc[j * N + k] += dot(Q[j], Qb[k]);
  }
  reduce_acc();
  if (lid != 0u) return;
  const float w = -sp.w_overlap;
  for (uint r = 0; r < N; ++r)
    for (uint c = 0; c < N; ++c) {
      const float h = w * acc[r * N + c];
      blocks[(K + 2u * p) * NN + r * N + c] = h;       // (a, b)
      blocks[(K + 2u * p + 1u) * NN + c * N + r] = h;  // (b, a) = (a, b)^T
    }
}
