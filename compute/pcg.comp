#version 450
// Block-Jacobi preconditioned conjugate gradients on (H + mu diag(H)) dx = -g (the damping and
// the inverse diagonal blocks from precondition.comp), the whole solve in one workgroup (K N
// unknowns: a few thousand), so that the iteration count is decided on the device and no
// scalar leaves it; update.comp then applies the step. Each invocation owns rows
// lid, lid + LANES, ...; r and p are read across invocations (the preconditioner's block, the
// product), so their updates end with a workgroup barrier.
// Vectors live in the Cg buffer: x, r, z, p, q, damping (K NP each). Every access to them here
// goes through its storage texel views, H and Minv (written by earlier dispatches) through
// their uniform texel views: on lavapipe those are gathers, where storage-buffer loads in this
// loop would each be a branchy loop over the lanes (shader_interface.h). A row of a block and
// a patch's segment of p are NP / 4 vec4 fetches.
#include "common.glsl"

layout(binding = kTexelMinv) uniform samplerBuffer minv4;       // the shape of H's blocks
layout(r32f, binding = kImageCg) coherent uniform imageBuffer cg_t;
layout(rgba32f, binding = kImageCg4) coherent readonly uniform imageBuffer cg4;  // cg as vec4s

// Vector v's entry for row (k, l) is at v + k NP + l: each patch's segment starts on a vec4.
const uint X = 0u, R = KNP, Z = 2u * KNP, PV = 3u * KNP, QV = 4u * KNP, DAMP = 5u * KNP;
const uint CHUNKS = NP / 4u;  // vec4s per row of a block, per patch segment

float cg_load(uint i) { return imageLoad(cg_t, int(i)).x; }
void cg_store(uint i, float v) { imageStore(cg_t, int(i), vec4(v)); }

// Row l of the NP-strided matrix at texel `row4` times the segment of vector `seg4`: the
// padding (columns N..NP-1, never written) is selected away, not multiplied.
float row_times_segment(samplerBuffer m, int row4, int seg4) {
  float s = 0.0;
  [[unroll]] for (uint t = 0; t < CHUNKS; ++t) {
    const bvec4 live = lessThan(uvec4(4u * t) + uvec4(0u, 1u, 2u, 3u), uvec4(N));
    s += dot(mix(vec4(0), texelFetch(m, row4 + int(t)), live), mix(vec4(0), imageLoad(cg4, seg4 + int(t)), live));
  }
  return s;
}

// Image writes of this workgroup visible to all its invocations.
void sync() {
  if (LANES > 1u) {
    memoryBarrierImage();
    barrier();
  }
}

// z = Minv r for row (k, l).
float precondition(uint k, uint l) { return row_times_segment(minv4, int((k * BS + l * NP) / 4u), int((R + k * NP) / 4u)); }

void main() {
  if (st.done != 0u) return;
  const uint lid = gl_LocalInvocationIndex;
  for (uint row = lid; row < KN; row += LANES) {
    const uint i = (row / N) * NP + row % N;
    cg_store(X + i, 0.0);
    cg_store(R + i, -gradient[row]);
  }
  sync();
  float rz_part = 0.0, rr_part = 0.0;
  for (uint row = lid; row < KN; row += LANES) {
    const uint k = row / N, l = row % N, i = k * NP + l;
    const float z = precondition(k, l), r = cg_load(R + i);
    cg_store(Z + i, z);
    cg_store(PV + i, z);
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
      const uint k = row / N, l = row % N, i = k * NP + l;
      float q = cg_load(DAMP + i) * cg_load(PV + i);
      for (uint b = block_row(k); b < block_row(k + 1u); ++b) {
        const uvec2 cb = block_col(b);
        q += row_times_segment(blocks4, int((cb.y * BS + l * NP) / 4u), int((PV + cb.x * NP) / 4u));
      }
      cg_store(QV + i, q);
      pq_part += cg_load(PV + i) * q;
    }
    const float pq = workgroup_sum(pq_part);
    if (!(pq > 0.0)) break;  // uniform: every invocation sums the same values
    const float alpha = rz / pq;  // x += alpha p, r -= alpha q
    for (uint row = lid; row < KN; row += LANES) {
      const uint i = (row / N) * NP + row % N;
      cg_store(X + i, cg_load(X + i) + alpha * cg_load(PV + i));
      cg_store(R + i, cg_load(R + i) - alpha * cg_load(QV + i));
    }
    sync();
    rz_part = 0.0;
    rr_part = 0.0;
    for (uint row = lid; row < KN; row += LANES) {
      const uint k = row / N, l = row % N, i = k * NP + l;
      const float z = precondition(k, l), r = cg_load(R + i);
      cg_store(Z + i, z);
      rz_part += r * z;
      rr_part += r * r;
    }
    const float rz_next = workgroup_sum(rz_part);
    rr = workgroup_sum(rr_part);
    const float beta = rz_next / rz;  // p = z + beta p
    rz = rz_next;
    for (uint row = lid; row < KN; row += LANES) {
      const uint i = (row / N) * NP + row % N;
      cg_store(PV + i, cg_load(Z + i) + beta * cg_load(PV + i));
    }
    sync();
    ++it;
  }
  if (lid == 0u) st.pcg_iterations += it;
}
