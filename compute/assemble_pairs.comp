#version 450
// Gauss-Newton normal equations at the current parameters, neighbour part: one workgroup per
// pair of patches (a, b), a < b, sharing vertices:
//   H_ab = -w_O sum over the shared vertices P_a^T P_b,
// summed through the pair's moments (add_overlap_block: no pass over the shared vertices),
// stored at block (a, b) and, transposed, at (b, a), so that the PCG's block rows need no
// transposes. Every invocation computes the block (uniform work); the first writes it.
#include "common.glsl"
#include "assembly.glsl"

void main() {
  const uint p = gl_WorkGroupID.x, lid = gl_LocalInvocationIndex;
  const uint cur = st.cur;
  const uvec4 info = pair_info[p];
  const PatchState pa = load_patch(cur, info.x), pb = load_patch(cur, info.y);
  clear_acc();
  add_overlap_block(K + p, pa, pb, -sp.w_overlap);
  if (lid != 0u) return;
  for (uint r = 0; r < N; ++r)
    for (uint c = 0; c < N; ++c) {
      const float h = acc[r * N + c];
      blocks[(K + 2u * p) * BS + r * NP + c] = h;       // (a, b)
      blocks[(K + 2u * p + 1u) * BS + c * NP + r] = h;  // (b, a) = (a, b)^T
    }
}
