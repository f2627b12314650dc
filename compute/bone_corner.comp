#version 450
// With the bones as unknowns, row i of the bones' corner of the normal equations (one
// workgroup per coefficient), at the current parameters:
//   H_c[i][i2]   = sum_j (s J_c)_j[i] . (s J_c)_j[i2] + H_a[i][i2] + prior [i == i2]
//   (B^T W)[i][i2] = sum over the patch rows of B[row][i] W[row][i2]
//   g_c[i]       = sum_j (s J_c)_j[i] . (s r)_j + prior c_i + g_a[i] + (H_a dc)_i
// H_c undamped: the PCG adds the damping and factors S = H_c + D_c - B^T W. Both symmetric:
// only i2 <= i is written.
#include "common.glsl"

void main() {
  const uint i = gl_WorkGroupID.x, lid = gl_LocalInvocationIndex;
  if (st.done != 0u || !bones_active()) return;
  const uint cur = st.cur;
  const float prior = bone_float(BI_PRIOR);
  for (uint i2 = lid; i2 <= i; i2 += LANES) {  // the lower triangles: all the PCG reads
    float h = bone_float(BI_HA + i * NB + i2) + (i == i2 ? prior : 0.0);
    for (uint j = 0; j < S; ++j) {
      const int row = int(BW_ROWS4 + j * ROW4 + N);
      h += dot(texelFetch(bones4_t, row + int(i)).xyz, texelFetch(bones4_t, row + int(i2)).xyz);
    }
    bones[BW_HC + i * NB + i2] = h;
  }
  // Row i of B^T W four columns an invocation, W's rows read as vec4s (rows NBP apart): half
  // the fetches of a column an invocation, each of them a call on llvmpipe. The patches
  // without samples have zero rows in B, summed all the same (a test of them would be a load
  // per patch inside the loop).
  for (uint c = lid; c < NBP / 4u && 4u * c <= i; c += LANES) {
    vec4 p = vec4(0);
    for (uint r = 0; r < KN; ++r)
      p += bone_float(BW_BORDER + r * NBP + i) * texelFetch(bones4_t, int((BW_W + r * NBP) / 4u + c));
    [[unroll]] for (uint q = 0; q < 4u; ++q)
      if (4u * c + q <= i) bones[BW_SCHUR + i * NB + 4u * c + q] = p[q];
  }
  float g = 0.0;
  for (uint j = lid; j < S; j += LANES) {
    const int row = int(BW_ROWS4 + j * ROW4 + N);
    g += dot(texelFetch(bones4_t, row + int(i)).xyz, texelFetch(bones4_t, row + int(NB)).xyz);
  }
  g = workgroup_sum(g);
  if (lid == 0u) {
    float ha = 0.0;
    for (uint i2 = 0; i2 < NB; ++i2) ha += bone_float(BI_HA + i * NB + i2) * bone_delta(cur, i2);
    const float c = texelFetch(params_t, int(bone_param(cur, i))).x;
    bones[BW_GC + i] = g + prior * c + bone_float(BI_GA + i) + ha;
  }
}
