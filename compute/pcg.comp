#version 450
// Block-Jacobi preconditioned conjugate gradients on (H + mu diag(H)) dx = -g, the whole solve
// in one workgroup (K N unknowns: a few thousand), so that the iteration count is decided on
// the device and no scalar leaves it; then the trial parameters
//   R' = exp([dtheta]x) R, t' = t + dt, alpha' = alpha + dalpha   in the other slot.
// Vectors live in the Cg buffer: x, r, z, p, q, damping (K N each).
#include "common.glsl"

layout(local_size_x = 256) in;

const uint X = 0u, R = KN, Z = 2u * KN, PV = 3u * KN, QV = 4u * KN, DAMP = 5u * KN;
shared float red_pq[64], red_rz[64], red_rr[64];

float sum_shared(float v, uint which) {
  float s = subgroupAdd(v);
  if (subgroupElect()) {
    if (which == 0u) red_pq[gl_SubgroupID] = s;
    else if (which == 1u) red_rz[gl_SubgroupID] = s;
    else red_rr[gl_SubgroupID] = s;
  }
  return 0.0;
}

float total(uint which) {
  float t = 0.0;
  for (uint g = 0; g < gl_NumSubgroups; ++g) t += which == 0u ? red_pq[g] : which == 1u ? red_rz[g] : red_rr[g];
  return t;
}

// z = Minv r for this invocation's row.
float precondition(uint row) {
  const uint k = row / N, l = row % N;
  float z = 0.0;
  for (uint c = 0; c < N; ++c) z += minv[k * NN + l * N + c] * cg[R + k * N + c];
  return z;
}

void sync() {
  memoryBarrierBuffer();
  barrier();
}

void main() {
  if (st.done != 0u) return;
  const uint lid = gl_LocalInvocationIndex;
  const float mu = st.mu;
  // The damped diagonal blocks, Cholesky-factored and inverted: Minv = L^-T L^-1.
  for (uint k = lid; k < K; k += 256u) {
    float A[NN];
    for (uint i = 0; i < NN; ++i) A[i] = blocks[k * NN + i];
    for (uint i = 0; i < N; ++i) {
      const float d = mu * max(A[i * N + i], 1e-9);
      cg[DAMP + k * N + i] = d;
      A[i * N + i] += d;
    }
    for (uint j = 0; j < N; ++j) {  // lower Cholesky factor in place
      float s = A[j * N + j];
      for (uint p = 0; p < j; ++p) s -= A[j * N + p] * A[j * N + p];
      const float ljj = sqrt(max(s, 1e-20));
      A[j * N + j] = ljj;
      for (uint i = j + 1u; i < N; ++i) {
        float t = A[i * N + j];
        for (uint p = 0; p < j; ++p) t -= A[i * N + p] * A[j * N + p];
        A[i * N + j] = t / ljj;
      }
    }
    float L[NN];  // L^-1, lower
    for (uint i = 0; i < NN; ++i) L[i] = 0.0;
    for (uint j = 0; j < N; ++j) {
      L[j * N + j] = 1.0 / A[j * N + j];
      for (uint i = j + 1u; i < N; ++i) {
        float t = 0.0;
        for (uint p = j; p < i; ++p) t -= A[i * N + p] * L[p * N + j];
        L[i * N + j] = t / A[i * N + i];
      }
    }
    for (uint i = 0; i < N; ++i)
      for (uint j = 0; j < N; ++j) {
        float t = 0.0;
        for (uint p = max(i, j); p < N; ++p) t += L[p * N + i] * L[p * N + j];
        minv[k * NN + i * N + j] = t;
      }
  }
  for (uint row = lid; row < KN; row += 256u) {
    cg[X + row] = 0.0;
    cg[R + row] = -gradient[row];
  }
  sync();
  float rz_part = 0.0, rr_part = 0.0;
  for (uint row = lid; row < KN; row += 256u) {
    const float z = precondition(row), r = cg[R + row];
    cg[Z + row] = z;
    cg[PV + row] = z;
    rz_part += r * z;
    rr_part += r * r;
  }
  sum_shared(rz_part, 1u);
  sum_shared(rr_part, 2u);
  sync();
  float rz = total(1u), rr = total(2u);
  const float stop = sp.pcg_tol * sp.pcg_tol * rr;
  uint it = 0u;
  while (it < sp.max_pcg && rr > stop) {
    // q = (H + D) p, block rows
    float pq_part = 0.0;
    for (uint row = lid; row < KN; row += 256u) {
      const uint k = row / N, l = row % N;
      float q = cg[DAMP + row] * cg[PV + row];
      for (uint b = block_row[k]; b < block_row[k + 1u]; ++b) {
        const uvec2 cb = block_col[b];
        const uint base = cb.y * NN + l * N, pc = PV + cb.x * N;
        for (uint c = 0; c < N; ++c) q += blocks[base + c] * cg[pc + c];
      }
      cg[QV + row] = q;
      pq_part += cg[PV + row] * q;
    }
    sum_shared(pq_part, 0u);
    sync();
    const float pq = total(0u);
    if (!(pq > 0.0)) break;  // uniform: every invocation sums the same values
    const float alpha = rz / pq;  // x += alpha p, r -= alpha q
    for (uint row = lid; row < KN; row += 256u) {
      cg[X + row] += alpha * cg[PV + row];
      cg[R + row] -= alpha * cg[QV + row];
    }
    sync();
    rz_part = 0.0;
    rr_part = 0.0;
    for (uint row = lid; row < KN; row += 256u) {
      const float z = precondition(row), r = cg[R + row];
      cg[Z + row] = z;
      rz_part += r * z;
      rr_part += r * r;
    }
    sum_shared(rz_part, 1u);
    sum_shared(rr_part, 2u);
    sync();
    const float rz_next = total(1u);
    rr = total(2u);
    const float beta = rz_next / rz;  // p = z + beta p
    rz = rz_next;
    for (uint row = lid; row < KN; row += 256u) cg[PV + row] = cg[Z + row] + beta * cg[PV + row];
    sync();
    ++it;
  }
  // Trial parameters in the other slot.
  const uint cur = st.cur;
  for (uint k = lid; k < K; k += 256u) {
    const uint src = param_base(cur, k), dst = param_base(1u - cur, k), dx = X + k * N;
    vec3 th = vec3(cg[dx], cg[dx + 1u], cg[dx + 2u]);
    const float angle = length(th);
    mat3 E = mat3(1.0);
    if (angle > 0.0) {  // Rodrigues: E = cos I + sin [a]x + (1 - cos) a a^T
      const vec3 a = th / angle;
      const float c = cos(angle), s = sin(angle);
      // GLSL matrices are column-major: E[col][row].
      E = c * mat3(1.0) + (1.0 - c) * outerProduct(a, a) + s * mat3(0, a.z, -a.y, -a.z, 0, a.x, a.y, -a.x, 0);
    }
    mat3 Rm;  // from row-major storage
    for (uint r = 0; r < 3u; ++r)
      for (uint c = 0; c < 3u; ++c) Rm[c][r] = params[src + 3u * r + c];
    const mat3 Rn = E * Rm;
    for (uint r = 0; r < 3u; ++r)
      for (uint c = 0; c < 3u; ++c) params[dst + 3u * r + c] = Rn[c][r];
    for (uint i = 0; i < 3u; ++i) params[dst + 9u + i] = params[src + 9u + i] + cg[dx + 3u + i];
    for (uint m = 0; m < M; ++m) params[dst + 12u + m] = params[src + 12u + m] + cg[dx + 6u + m];
  }
  if (lid == 0u) st.pcg_iterations += it;
}
