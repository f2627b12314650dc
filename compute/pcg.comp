#version 450
// Block-Jacobi preconditioned conjugate gradients on (H + mu diag(H)) dx = -g (the damping and
// the inverse diagonal blocks from precondition.comp), the whole solve in one workgroup (K N
// unknowns: a few thousand), so that the iteration count is decided on the device and no
// scalar leaves it; update.comp then applies the step. Each invocation owns rows
// lid, lid + LANES, ...; r and p are read across invocations (the preconditioner's block, the
// product), so their updates end with a workgroup barrier.
// Vectors live in the Cg buffer: x, r, z, p, q, damping (K N each). Every access to them here
// goes through its storage texel view, H and Minv (written by earlier dispatches) through
// their uniform texel views: on lavapipe those are gathers, where storage-buffer loads in this
// loop would each be a branchy loop over the lanes (shader_interface.h).
#include "common.glsl"

layout(binding = kTexelBlocks) uniform samplerBuffer blocks_t;
layout(binding = kTexelMinv) uniform samplerBuffer minv_t;
layout(r32f, binding = kImageCg) coherent uniform imageBuffer cg_t;

const uint X = 0u, R = KN, Z = 2u * KN, PV = 3u * KN, QV = 4u * KN, DAMP = 5u * KN;

float cg_load(uint i) { return imageLoad(cg_t, int(i)).x; }
void cg_store(uint i, float v) { imageStore(cg_t, int(i), vec4(v)); }
float h_entry(uint i) { return texelFetch(blocks_t, int(i)).x; }

// Image writes of this workgroup visible to all its invocations.
void sync() {
  if (LANES > 1u) {
    memoryBarrierImage();
    barrier();
  }
}

// z = Minv r for one row.
float precondition(uint row) {
  const uint k = row / N, l = row % N;
  float z = 0.0;
  for (uint c = 0; c < N; ++c) z += texelFetch(minv_t, int(k * NN + l * N + c)).x * cg_load(R + k * N + c);
  return z;
}

void main() {
  if (st.done != 0u) return;
  const uint lid = gl_LocalInvocationIndex;
  for (uint row = lid; row < KN; row += LANES) {
    cg_store(X + row, 0.0);
    cg_store(R + row, -gradient[row]);
  }
  sync();
  float rz_part = 0.0, rr_part = 0.0;
  for (uint row = lid; row < KN; row += LANES) {
    const float z = precondition(row), r = cg_load(R + row);
    cg_store(Z + row, z);
    cg_store(PV + row, z);
    rz_part += r * z;
    rr_part += r * r;
  }
  sync();
  float rz = workgroup_sum(rz_part), rr = workgroup_sum(rr_part);
  const float stop = sp.pcg_tol * sp.pcg_tol * rr;
  uint it = 0u;
  while (it < sp.max_pcg && rr > stop) {
    // q = (H + D) p, block rows
    float pq_part = 0.0;
    for (uint row = lid; row < KN; row += LANES) {
      const uint k = row / N, l = row % N;
      float q = cg_load(DAMP + row) * cg_load(PV + row);
      for (uint b = block_row(k); b < block_row(k + 1u); ++b) {
        const uvec2 cb = block_col(b);
        const uint base = cb.y * NN + l * N, pc = PV + cb.x * N;
        for (uint c = 0; c < N; ++c) q += h_entry(base + c) * cg_load(pc + c);
      }
      cg_store(QV + row, q);
      pq_part += cg_load(PV + row) * q;
    }
    const float pq = workgroup_sum(pq_part);
    if (!(pq > 0.0)) break;  // uniform: every invocation sums the same values
    const float alpha = rz / pq;  // x += alpha p, r -= alpha q
    for (uint row = lid; row < KN; row += LANES) {
      cg_store(X + row, cg_load(X + row) + alpha * cg_load(PV + row));
      cg_store(R + row, cg_load(R + row) - alpha * cg_load(QV + row));
    }
    sync();
    rz_part = 0.0;
    rr_part = 0.0;
    for (uint row = lid; row < KN; row += LANES) {
      const float z = precondition(row), r = cg_load(R + row);
      cg_store(Z + row, z);
      rz_part += r * z;
      rr_part += r * r;
    }
    const float rz_next = workgroup_sum(rz_part);
    rr = workgroup_sum(rr_part);
    const float beta = rz_next / rz;  // p = z + beta p
    rz = rz_next;
    for (uint row = lid; row < KN; row += LANES) cg_store(PV + row, cg_load(Z + row) + beta * cg_load(PV + row));
    sync();
    ++it;
  }
  if (lid == 0u) st.pcg_iterations += it;
}
