#version 450
// Gauss-Newton normal equations at the current parameters, the overlap's blocks: one invocation
// per moment record, K + P of them:
//   q < K:     patch q's diagonal overlap block  w_O sum (c - 1) P^T P over its vertices,
//              into the spare block K + 2P + q, which assemble_diag (dispatched after) adds to
//              the rest of H_qq;
//   q = K + p: pair p = (a, b), a < b:  H_ab = -w_O sum over the shared vertices P_a^T P_b,
//              stored at block (a, b) and, transposed, at (b, a), so that the PCG's block rows
//              need no transposes.
// Each from its moments (add_overlap_block: no pass over the vertices). One record per
// invocation, not per workgroup: a block is a few hundred operations, and a workgroup's lanes
// then share nothing but SIMD.
#include "common.glsl"
#include "assembly.glsl"

layout(rgba32f, binding = kImageBlocks) writeonly uniform imageBuffer blocks_out;  // H as vec4s

// Row r of the block as NP / 4 vec4s (the padding zero), transposed or not, at block `dst`.
void store_rows(uint dst, bool transposed) {
  [[unroll]] for (uint r = 0; r < N; ++r)
    [[unroll]] for (uint t = 0; t < NP / 4u; ++t) {
      vec4 row = vec4(0);
      [[unroll]] for (uint i = 0; i < 4u; ++i) {
        const uint c = 4u * t + i;
        row[i] = c < N ? (transposed ? acc[c * N + r] : acc[r * N + c]) : 0.0;
      }
      imageStore(blocks_out, int(dst * BS / 4u + r * NP / 4u + t), row);
    }
}

void main() {
  const uint q = gl_GlobalInvocationID.x;
  if (q >= K + P) return;
  const uint cur = st.cur;
  clear_acc();
  if (q < K) {
    const PatchState ps = load_patch_fetched(cur, q);
    add_overlap_block(q, ps, ps, sp.w_overlap);
    store_rows(K + 2u * P + q, false);
    return;
  }
  const uint p = q - K;
  const uvec4 info = pair_info(p);
  const PatchState pa = load_patch_fetched(cur, info.x), pb = load_patch_fetched(cur, info.y);
  add_overlap_block(q, pa, pb, -sp.w_overlap);
  store_rows(K + 2u * p, false);      // (a, b)
  store_rows(K + 2u * p + 1u, true);  // (b, a) = (a, b)^T
}
