#version 450
// Gauss-Newton normal equations at the current parameters, neighbour part: one invocation per
// pair of patches (a, b), a < b, sharing vertices:
//   H_ab = -w_O sum over the shared vertices P_a^T P_b,
// summed through the pair's moments (add_overlap_block: no pass over the shared vertices),
// stored at block (a, b) and, transposed, at (b, a), so that the PCG's block rows need no
// transposes. One pair per invocation, not per workgroup: the block is a few hundred
// operations, and a workgroup's lanes then share nothing but SIMD.
#include "common.glsl"
#include "assembly.glsl"

layout(rgba32f, binding = kImageBlocks) writeonly uniform imageBuffer blocks_out;  // H as vec4s

void main() {
  const uint p = gl_GlobalInvocationID.x;
  if (p >= P) return;
  const uint cur = st.cur;
  const uvec4 info = pair_info(p);
  const PatchState pa = load_patch_fetched(cur, info.x), pb = load_patch_fetched(cur, info.y);
  clear_acc();
  add_overlap_block(K + p, pa, pb, -sp.w_overlap);
  // Row r of (a, b) and of (b, a) = (a, b)^T as NP / 4 vec4 stores each (the padding zero).
  const uint ab = (K + 2u * p) * BS / 4u, ba = (K + 2u * p + 1u) * BS / 4u;
  [[unroll]] for (uint r = 0; r < N; ++r)
    [[unroll]] for (uint t = 0; t < NP / 4u; ++t) {
      vec4 row = vec4(0), col = vec4(0);
      [[unroll]] for (uint i = 0; i < 4u; ++i) {
        const uint c = 4u * t + i;
        row[i] = c < N ? acc[r * N + c] : 0.0;
        col[i] = c < N ? acc[c * N + r] : 0.0;
      }
      imageStore(blocks_out, int(ab + r * NP / 4u + t), row);
      imageStore(blocks_out, int(ba + r * NP / 4u + t), col);
    }
}
