#version 450
// The Levenberg-damped diagonal blocks D_k = H_kk + mu diag(H_kk) and their inverses, the
// PCG's block-Jacobi preconditioner, one invocation per patch: Cholesky D = L L^T, then
// D^-1 = L^-T L^-1. Fully unrolled, so that the N x N arrays stay in registers (on lavapipe a
// dynamically indexed private array costs a loop over the SIMD lanes per access): every loop
// has constant bounds and tests the triangle inside, since Mesa's NIR leaves a loop whose
// bounds depend on an outer index rolled, and the nest around it with it
// (docs/performance.md#triangular-loops).
#extension GL_EXT_control_flow_attributes : require
#include "common.glsl"

const uint DAMP = 5u * KNP;  // in Cg: x, r, z, p, q, damping

void main() {
  const uint k = gl_GlobalInvocationID.x;
  if (k >= K || st.done != 0u) return;
  const float mu = st.mu;
  float A[NN];  // H_kk through its texel view, a row at a time (rows NP apart)
  [[unroll]] for (uint r = 0; r < N; ++r)
    [[unroll]] for (uint t = 0; t < NP / 4u; ++t) {
      const vec4 h = texelFetch(blocks4, int((k * BS + r * NP) / 4u + t));
      [[unroll]] for (uint i = 0; i < 4u; ++i)
        if (4u * t + i < N) A[r * N + 4u * t + i] = h[i];
    }
  [[unroll]] for (uint i = 0; i < N; ++i) {
    const float d = mu * max(A[i * N + i], 1e-9);
    cg[DAMP + k * NP + i] = d;
    A[i * N + i] += d;
  }
  [[unroll]] for (uint j = 0; j < N; ++j) {  // lower Cholesky factor in place
    float s = A[j * N + j];
    [[unroll]] for (uint p = 0; p < N; ++p)
      if (p < j) s -= A[j * N + p] * A[j * N + p];
    const float ljj = sqrt(max(s, 1e-20));
    A[j * N + j] = ljj;
    [[unroll]] for (uint i = 0; i < N; ++i) {
      if (i <= j) continue;
      float t = A[i * N + j];
      [[unroll]] for (uint p = 0; p < N; ++p)
        if (p < j) t -= A[i * N + p] * A[j * N + p];
      A[i * N + j] = t / ljj;
    }
  }
  float L[NN];  // L^-1, lower
  [[unroll]] for (uint i = 0; i < NN; ++i) L[i] = 0.0;
  [[unroll]] for (uint j = 0; j < N; ++j) {
    L[j * N + j] = 1.0 / A[j * N + j];
    [[unroll]] for (uint i = 0; i < N; ++i) {
      if (i <= j) continue;
      float t = 0.0;
      [[unroll]] for (uint p = 0; p < N; ++p)
        if (p >= j && p < i) t -= A[i * N + p] * L[p * N + j];
      L[i * N + j] = t / A[i * N + i];
    }
  }
  [[unroll]] for (uint i = 0; i < N; ++i)
    [[unroll]] for (uint j = 0; j < N; ++j) {
      float t = 0.0;
      [[unroll]] for (uint p = 0; p < N; ++p)
        if (p >= max(i, j)) t += L[p * N + i] * L[p * N + j];
      minv[k * BS + i * NP + j] = t;
    }
}
