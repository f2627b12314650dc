#version 450
// With the bones as unknowns, the border of H = J^T J: per patch k (one workgroup) its N x NB
// block B_k = sum over its samples of (s Q)^T (s J_c), from bone_rows' rows. Patches without
// samples get zeros, and so does each row's padding (NB to NBP).
#include "common.glsl"

void main() {
  const uint k = gl_WorkGroupID.x, lid = gl_LocalInvocationIndex;
  if (!bones_active()) return;
  const uvec4 info = patch_info[k];
  for (uint t = lid; t < N * NBP; t += LANES) {
    const uint l = t / NBP, i = t % NBP;
    float b = 0.0;
    const uint j1 = i < NB ? info.z + info.w : info.z;  // none for the padding
    for (uint j = info.z; j < j1; ++j) {
      const int row = int(BW_ROWS4 + j * ROW4);
      b += dot(texelFetch(bones4_t, row + int(l)).xyz, texelFetch(bones4_t, row + int(N + i)).xyz);
    }
    bones[BW_BORDER + (k * N + l) * NBP + i] = b;
  }
}
