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

void main() {
  const uint q = gl_GlobalInvocationID.x;
  if (q >= K + P) return;
  const uint cur = st.cur;
  clear_acc();
  const bool diagonal = q < K;
  uvec2 ab = uvec2(q);  // the patch twice, or the pair's two (fetched only for a pair record)
  if (!diagonal) ab = pair_info(q - K).xy;
  const PatchState pa = load_patch(cur, ab.x), pb = load_patch(cur, ab.y);
  add_overlap_block(q, pa, pb, diagonal ? sp.w_overlap : -sp.w_overlap);
  if (diagonal) {
    store_block(K + 2u * P + q, kAsIs);
    return;
  }
  const uint p = q - K;
  store_block(K + 2u * p, kAsIs);             // (a, b)
  store_block(K + 2u * p + 1u, kTransposed);  // (b, a) = (a, b)^T
}
