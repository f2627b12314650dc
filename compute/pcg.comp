#version 450
// Block-Jacobi preconditioned conjugate gradients on (H + mu diag(H)) dx = -g (the damping and
// the inverse diagonal blocks from precondition.comp), the whole solve in one workgroup (K N
// unknowns: a few thousand), so that the iteration count is decided on the device and no
// scalar leaves it; update.comp then applies the step. Each invocation owns patches
// lid, lid + LANES, ... and their N rows (unrolled); p is read across invocations (the
// product), so the vectors' updates end with a workgroup barrier.
// Per patch, not per row, and a call over several dispatches where needed, because llvmpipe
// ends every loop of an invocation once all of them together have gone round 65,535 times
// (LP_MAX_TGSI_LOOP_ITERATIONS, shared by a shader's loops; unrolled loops do not count), its
// last iteration's sums cut short (and in a workgroup of several SIMD chunks, what follows the
// loop not run at all). A patch per invocation goes round about 300 times a CG iteration at
// 165 patches and 8 lanes (the budget ends a call after 208), the joint kernel's loops over the
// NB bones about 800 (82). So on a CPU device the host measures where (kPcgCalibrate) and a
// dispatch runs at most a slice below that (the push value), leaving the call open for the
// next dispatch, which resumes it (docs/design.md#pcg-stop); a call that ends neither
// converged nor at max_pcg is flagged in State::pcg_stop (set before the loop, cleared after
// it) and the host fails the solve.
// Vectors live in the Cg buffer: x, r, z, p, q, damping (K NP each). Every access to them here
// goes through its storage texel views, H through its storage view and Minv through its
// uniform texel view (both written by earlier dispatches): on lavapipe those are gathers,
// where storage-buffer loads in this loop would each be a branchy loop over the lanes
// (shader_interface.h). A row of a block and
// a patch's segment of p are NP / 4 vec4 fetches.
// With the bones as unknowns (docs/design.md#bone-inference) the vectors gain NB bone rows,
// kept in shared memory (in Cg between a call's dispatches): the product adds B p_c to the patches' rows and B^T p_p + (H_c + D_c)
// p_c to the bones', and the preconditioner keeps the border, M = [D B; B^T H_c + D_c], solved
// through its Schur complement S = H_c + D_c - B^T W (W = D^-1 B, bone_schur.comp):
// z_c = S^-1 (r_c - W^T r_p), z_p = D^-1 r_p - W z_c. S is factored here, once per dispatch
// (H_c + D_c alone, block-Jacobi, where S is not positive definite). Two pipelines of this
// kernel, specialized with and without the bones (kSpecBonesOn), so that the one without bones
// has none of their code (lavapipe runs an if's body masked whatever its condition); a step
// dispatches the one of its kind (command_program.h), and each returns at once unless the
// bones buffer's header agrees with it.
#include "common.glsl"

layout(constant_id = kSpecBonesOn) const uint BONES_ON = 0;
const bool BONES = BONES_ON != 0u;
layout(push_constant) uniform Push { uint value; } pc;  // the mode and the slice (shader_interface.h)

layout(binding = kTexelMinv) uniform samplerBuffer minv4;       // the shape of H's blocks
layout(r32f, binding = kImageCg) coherent uniform imageBuffer cg_t;
layout(rgba32f, binding = kImageCg4) coherent uniform imageBuffer cg4;  // cg as vec4s

// Vector v's entry for row (k, l) is at v + k NP + l: each patch's segment starts on a vec4.
const uint X = 0u, R = KNP, Z = 2u * KNP, PV = 3u * KNP, QV = 4u * KNP, DAMP = 5u * KNP;
const uint CHUNKS = NP / 4u;  // vec4s per row of a block, per patch segment

float cg_load(uint i) { return imageLoad(cg_t, int(i)).x; }
void cg_store(uint i, float v) { imageStore(cg_t, int(i), vec4(v)); }

// Image and shared writes of this workgroup visible to all its invocations.
void sync() {
  if (LANES > 1u) {
    memoryBarrierImage();
    memoryBarrierShared();
    barrier();
  }
}

// The bones' rows of x, r, z, p, q, and t = W^T r_p; H_c + D_c and the factor L of S (or of
// H_c + D_c), lower triangles packed: (i, i2 <= i) at i (i + 1) / 2 + i2.
const uint BX = 0u, BR = 1u, BZ = 2u, BP = 3u, BQ = 4u, BT = 5u;
const uint TRI = kMaxBones * (kMaxBones + 1u) / 2u;
shared float bv[6][kMaxBones];
shared float hd[TRI], lf[TRI], li[TRI];  // li: L^-1, lower, packed as lf
shared uint schur;  // 1: lf factors S, 0: H_c + D_c
uint tri(uint i, uint i2) { return i * (i + 1u) / 2u + i2; }
float hd_at(uint i, uint i2) { return i >= i2 ? hd[tri(i, i2)] : hd[tri(i2, i)]; }

// lf = L L^T in place; false at a pivot that is not clearly positive (`full`: the whole
// factorization even so, for calibration's loop rounds).
bool factor_bones(bool full) {
  for (uint j = 0; j < NB; ++j) {
    float s = lf[tri(j, j)];
    for (uint p = 0; p < j; ++p) s -= lf[tri(j, p)] * lf[tri(j, p)];
    if (!(s > 1e-6 * hd[tri(j, j)]) && !full) return false;
    const float ljj = sqrt(s);
    lf[tri(j, j)] = ljj;
    for (uint i = j + 1u; i < NB; ++i) {
      float t = lf[tri(i, j)];
      for (uint p = 0; p < j; ++p) t -= lf[tri(i, p)] * lf[tri(j, p)];
      lf[tri(i, j)] = t / ljj;
    }
  }
  return true;
}

// The bones' setup, from bone_corner.comp's H_c, B^T W and g_c: the damped corner and its
// factor (again in each dispatch of a call: shared memory does not outlive one). Every
// invocation calls it (barriers). `calibrate`: every loop in full, as on a real system.
void setup_bones(bool calibrate) {
  const uint lid = gl_LocalInvocationIndex;
  const float mu = st.mu;
  for (uint t = lid; t < NB * NB; t += LANES) {
    const uint i = t / NB, i2 = t % NB;
    if (i2 > i) continue;
    float h = bone_float(BW_HC + t);
    if (i == i2) h += mu * max(h, 1e-9);  // Levenberg, as the patches' blocks
    hd[tri(i, i2)] = h;
    lf[tri(i, i2)] = h - bone_float(BW_SCHUR + t);
  }
  memoryBarrierShared();
  barrier();
  if (lid == 0u) {
    schur = factor_bones(calibrate) || calibrate ? 1u : 0u;
    if (schur == 0u) {
      for (uint t = 0; t < NB * (NB + 1u) / 2u; ++t) lf[t] = hd[t];
      factor_bones(false);  // H_c + D_c: positive definite (the prior)
    }
  }
  memoryBarrierShared();
  barrier();
  // li = L^-1, a column per invocation (columns are independent): li_jj = 1 / l_jj,
  // li_ij = -(sum_{p = j}^{i - 1} l_ip li_pj) / l_ii for i > j. Made once per call, so that each
  // preconditioning is two triangular products spread over the invocations instead of two
  // substitutions in invocation 0 (which spent most of its share of llvmpipe's loop budget).
  for (uint j = lid; j < NB; j += LANES) {
    li[tri(j, j)] = 1.0 / lf[tri(j, j)];
    for (uint i = j + 1u; i < NB; ++i) {
      float t = 0.0;
      for (uint p = j; p < i; ++p) t -= lf[tri(i, p)] * li[tri(p, j)];
      li[tri(i, j)] = t / lf[tri(i, i)];
    }
  }
  memoryBarrierShared();
  barrier();
}

// Four of the bones' entries from `slot` from i4 on, those past NB zero (never written).
vec4 bv4(uint slot, uint i4) {
  const bvec4 live = lessThan(uvec4(i4) + uvec4(0u, 1u, 2u, 3u), uvec4(NB));
  return mix(vec4(0), vec4(bv[slot][min(i4, NB - 1u)], bv[slot][min(i4 + 1u, NB - 1u)],
                           bv[slot][min(i4 + 2u, NB - 1u)], bv[slot][min(i4 + 3u, NB - 1u)]), live);
}

// out[i] = sum over the patch rows of M[row][i] v[row] for i < NB, M at `base` in the bones
// buffer (the border or W, rows NBP apart), v at `vec` in Cg: four columns at a time, a vec4
// fetch of each row's (a quarter of the fetches and of the loops' rounds, against
// llvmpipe's loop budget, of a column at a time).
void bone_dots(uint base, uint vec, uint out_slot) {
  const uint lid = gl_LocalInvocationIndex;
  for (uint c = 0; c < NBP / 4u; ++c) {
    vec4 part = vec4(0);
    for (uint k = lid; k < K; k += LANES)
      [[unroll]] for (uint l = 0; l < N; ++l)
        part += texelFetch(bones4_t, int((base + (k * N + l) * NBP) / 4u + c)) * cg_load(vec + k * NP + l);
    const vec4 s = vec4(workgroup_sum(part.x), workgroup_sum(part.y), workgroup_sum(part.z), workgroup_sum(part.w));
    if (lid == 0u)
      [[unroll]] for (uint q = 0; q < 4u; ++q)
        if (4u * c + q < NB) bv[out_slot][4u * c + q] = s[q];
  }
  memoryBarrierShared();
  barrier();
}

// The bones' part of z = M^-1 r before the patches' rows: z_c = L^-T L^-1 (r_c - W^T r_p)
// (W^T r_p left out with the block-Jacobi fallback). Every invocation calls it.
// A row per invocation: y = L^-1 (r_c - t) into bv[BQ] (free between the product's uses of
// q_c), then z_c = L^-T y.
void precondition_bones() {
  if (schur != 0u) bone_dots(BW_W, R, BT);
  const uint lid = gl_LocalInvocationIndex;
  for (uint i = lid; i < NB; i += LANES) {
    float s = 0.0;
    for (uint i2 = 0; i2 <= i; ++i2) s += li[tri(i, i2)] * (bv[BR][i2] - (schur != 0u ? bv[BT][i2] : 0.0));
    bv[BQ][i] = s;
  }
  memoryBarrierShared();
  barrier();
  for (uint i = lid; i < NB; i += LANES) {
    float s = 0.0;
    for (uint i2 = i; i2 < NB; ++i2) s += li[tri(i2, i)] * bv[BQ][i2];
    bv[BZ][i] = s;
  }
  memoryBarrierShared();
  barrier();
}

// Row `row` of W z_c (0 with the fallback) and of B p_c.
// (Unrolled: called per row, a loop here would spend llvmpipe's loop budget NB times a row.)
float w_times_zc(uint row) {
  float s = 0.0;
  if (schur != 0u)
    [[unroll]] for (uint c = 0; c < NBP / 4u; ++c)
      s += dot(texelFetch(bones4_t, int((BW_W + row * NBP) / 4u + c)), bv4(BZ, 4u * c));
  return s;
}
float border_times_pc(uint row) {
  float s = 0.0;
  [[unroll]] for (uint c = 0; c < NBP / 4u; ++c)
    s += dot(texelFetch(bones4_t, int((BW_BORDER + row * NBP) / 4u + c)), bv4(BP, 4u * c));
  return s;
}
// Invocation 0's share of a dot product over the bones' rows.
float bone_dot(uint a, uint b) {
  float s = 0.0;
  if (gl_LocalInvocationIndex == 0u)
    for (uint i = 0; i < NB; ++i) s += bv[a][i] * bv[b][i];
  return s;
}

// Which of a row's vec4 `t` are columns (< N), not padding.
bvec4 live_chunk(uint t) { return lessThan(uvec4(4u * t) + uvec4(0u, 1u, 2u, 3u), uvec4(N)); }
// The vec4s of `seg4` (a patch's segment of a vector in Cg), the padding zeroed.
void load_segment(int seg4, out vec4 v[CHUNKS]) {
  [[unroll]] for (uint t = 0; t < CHUNKS; ++t) v[t] = mix(vec4(0), imageLoad(cg4, seg4 + int(t)), live_chunk(t));
}
// v into the segment at `seg4` (its padding zero). The vectors' updates go a vec4 at a time:
// a row at a time they were three times the image operations of the product's fetches.
void store_segment(int seg4, const vec4 v[CHUNKS]) {
  [[unroll]] for (uint t = 0; t < CHUNKS; ++t) imageStore(cg4, seg4 + int(t), v[t]);
}
int segment(uint vec, uint k) { return int((vec + k * NP) / 4u); }
// A row's vec4 `t` (h) times the segment v's (v's padding already zero, so the matrix's,
// never written, multiplies zeros: selected away too, in case it holds a NaN).
float chunk_dot(vec4 h, const vec4 v[CHUNKS], uint t) { return dot(mix(vec4(0), h, live_chunk(t)), v[t]); }
// Row `row4` of Minv, then of H's blocks, times the segment v. H's through its storage view (an
// inlined gather on llvmpipe, not a call: a CG iteration 0.071 -> 0.067 ms on the default model).
float minv_row_times(int row4, const vec4 v[CHUNKS]) {
  float s = 0.0;
  [[unroll]] for (uint t = 0; t < CHUNKS; ++t) s += chunk_dot(texelFetch(minv4, row4 + int(t)), v, t);
  return s;
}
float block_row_times(int row4, const vec4 v[CHUNKS]) {
  float s = 0.0;
  [[unroll]] for (uint t = 0; t < CHUNKS; ++t) s += chunk_dot(imageLoad(blocks_rw, row4 + int(t)), v, t);
  return s;
}

// Patch k's rows of z = M^-1 r (the bones' part of z_c already in bv[BZ]): its segment of r
// fetched once for the N rows of Minv_kk. Adds r.z and r.r over the rows to the partial sums;
// `first` also starts p = z.
void precondition_patch(uint k, bool first, inout float rz_part, inout float rr_part) {
  vec4 rk[CHUNKS], zk[CHUNKS];
  load_segment(segment(R, k), rk);
  [[unroll]] for (uint t = 0; t < CHUNKS; ++t) zk[t] = vec4(0);
  [[unroll]] for (uint l = 0; l < N; ++l) {
    const float z = minv_row_times(int((k * BS + l * NP) / 4u), rk) - (BONES ? w_times_zc(k * N + l) : 0.0);
    const float r = rk[l / 4u][l % 4u];
    zk[l / 4u][l % 4u] = z;
    rz_part += r * z;
    rr_part += r * r;
  }
  store_segment(segment(Z, k), zk);
  if (first) store_segment(segment(PV, k), zk);
}

// The bones' rows of x, r and p: x_c = 0, r_c = -g_c at a call's start, else where the last
// dispatch left them (`load`: x_c is the step it wrote at CG_BONES), or r_c and p_c stored for
// the next (`!load`).
void bone_vectors(bool start, bool load) {
  const uint lid = gl_LocalInvocationIndex;
  for (uint i = lid; i < NB; i += LANES) {
    if (start) {
      bv[BX][i] = 0.0;
      bv[BR][i] = -bone_float(BW_GC + i);
    } else if (load) {
      bv[BX][i] = cg_load(CG_BONES + i);
      bv[BR][i] = cg_load(CG_BONES_OPEN + i);
      bv[BP][i] = cg_load(CG_BONES_OPEN + NB + i);
    } else {
      cg_store(CG_BONES_OPEN + i, bv[BR][i]);
      cg_store(CG_BONES_OPEN + NB + i, bv[BP][i]);
    }
  }
  memoryBarrierShared();
  barrier();
}

// A call runs over one dispatch or more: the first (kPcgStart) starts it, and at most the
// push value's slice of iterations later leaves it open (its vectors in Cg, its scalars in State) for the next
// (kPcgResume), so that no dispatch runs more iterations than llvmpipe's loop budget allows.
// How it ended goes into State: iterations, relative residual, and pcg_stop when it ended
// neither converged nor at max_pcg.
void main() {
  if (st.done != 0u || bones_active() != BONES) return;
  const uint mode = pc.value & kPcgModeMask, slice = pc.value >> kPcgSliceShift;
  const bool calibrate = mode == kPcgCalibrate, start = mode != kPcgResume;
  if (!start && st.pcg_open == 0u) return;  // nothing left open: the call ended
  const uint lid = gl_LocalInvocationIndex;
  const bool bones = BONES;  // a constant: the branches on it are compiled in or out
  if (start) {
    if (lid == 0u && st.pcg_open != 0u) st.pcg_stop |= kPcgCutShort;  // the last call never ended
    for (uint k = lid; k < K; k += LANES)
      [[unroll]] for (uint l = 0; l < N; ++l) {
        cg_store(X + k * NP + l, 0.0);
        cg_store(R + k * NP + l, -gradient[k * N + l]);
      }
    sync();
  }
  if (bones) {
    setup_bones(calibrate);
    bone_vectors(start, true);
  }
  float rz, rr, rr0, bx;
  uint it;
  if (start) {
    if (bones) precondition_bones();
    float rz_part = 0.0, rr_part = 0.0;
    for (uint k = lid; k < K; k += LANES) precondition_patch(k, true, rz_part, rr_part);
    if (bones) {
      rz_part += bone_dot(BR, BZ);
      rr_part += bone_dot(BR, BR);
      if (lid == 0u)
        for (uint i = 0; i < NB; ++i) bv[BP][i] = bv[BZ][i];
    }
    sync();
    rz = workgroup_sum(rz_part);
    rr = workgroup_sum(rr_part);
    rr0 = rr;
    // b.x for b = -g, summed as x grows: b.x_k = sum_j alpha_j r_j.z_j (b.p_j = r_j.p_j = r_j.z_j),
    // a sum of positive terms. It prices the step: E = |r(dx)|^2 falls by
    // m = -2 g.dx - dx.H dx = b.x + dx.D dx >= b.x when (H + D) dx = b (accept.comp).
    bx = 0.0;
    it = 0u;
  } else {
    rz = st.pcg_rz;
    rr = st.pcg_rr;
    rr0 = st.pcg_rr0;
    bx = st.model_decrease;
    it = st.pcg_call_iterations;
  }
  const float stop = sp.pcg_tol * sp.pcg_tol * rr0;
  const uint first = it, last = slice == 0u ? sp.max_pcg : min(sp.max_pcg, it + slice);
  bool breakdown = false;
  // Flagged as cut short until the loop is seen to end: a workgroup of several SIMD chunks that
  // llvmpipe cuts may not run what follows the loop at all.
  const uint stop_before = st.pcg_stop;
  sync();
  if (lid == 0u) {
    st.pcg_stop = stop_before | kPcgCutShort;
    st.dispatch_pcg_resume[0] = 0u;
  }
  while (it < last && (rr > stop || calibrate)) {
    // q = (H + D) p, a block row per invocation (and the border's columns): each block's
    // segment of p is fetched once for its N rows, which on lavapipe's gathers is about half
    // the fetches of a row per invocation.
    float pq_part = 0.0;
    for (uint k = lid; k < K; k += LANES) {
      vec4 qk[CHUNKS], pk[CHUNKS], dk[CHUNKS];
      load_segment(segment(PV, k), pk);
      load_segment(segment(DAMP, k), dk);
      [[unroll]] for (uint t = 0; t < CHUNKS; ++t) qk[t] = dk[t] * pk[t];
      for (uint b = block_row(k); b < block_row(k + 1u); ++b) {
        const uvec2 cb = block_col(b);
        vec4 pj[CHUNKS];
        load_segment(segment(PV, cb.x), pj);
        [[unroll]] for (uint l = 0; l < N; ++l)
          qk[l / 4u][l % 4u] += block_row_times(int((cb.y * BS + l * NP) / 4u), pj);
      }
      if (bones)
        [[unroll]] for (uint l = 0; l < N; ++l) qk[l / 4u][l % 4u] += border_times_pc(k * N + l);
      store_segment(segment(QV, k), qk);
      [[unroll]] for (uint t = 0; t < CHUNKS; ++t) pq_part += dot(pk[t], qk[t]);
    }
    if (bones) {  // q_c = B^T p_p + (H_c + D_c) p_c
      bone_dots(BW_BORDER, PV, BQ);
      for (uint i = lid; i < NB; i += LANES) {  // a row each: NB / LANES rounds of the loop budget, not NB
        float h = 0.0;
        for (uint i2 = 0; i2 < NB; ++i2) h += hd_at(i, i2) * bv[BP][i2];
        bv[BQ][i] += h;
      }
      sync();
      pq_part += bone_dot(BP, BQ);
    }
    const float pq = workgroup_sum(pq_part);
    if (!(pq > 0.0) && !calibrate) {  // uniform: every invocation sums the same values
      breakdown = true;
      break;
    }
    const float alpha = rz / pq;  // x += alpha p, r -= alpha q
    bx += alpha * rz;
    for (uint k = lid; k < K; k += LANES) {
      vec4 xk[CHUNKS], rk[CHUNKS], pk[CHUNKS], qk[CHUNKS];
      load_segment(segment(X, k), xk);
      load_segment(segment(R, k), rk);
      load_segment(segment(PV, k), pk);
      load_segment(segment(QV, k), qk);
      [[unroll]] for (uint t = 0; t < CHUNKS; ++t) {
        xk[t] += alpha * pk[t];
        rk[t] -= alpha * qk[t];
      }
      store_segment(segment(X, k), xk);
      store_segment(segment(R, k), rk);
    }
    if (bones && lid == 0u)
      for (uint i = 0; i < NB; ++i) {
        bv[BX][i] += alpha * bv[BP][i];
        bv[BR][i] -= alpha * bv[BQ][i];
      }
    sync();
    if (bones) precondition_bones();
    float rz_part = 0.0, rr_part = 0.0;
    for (uint k = lid; k < K; k += LANES) precondition_patch(k, false, rz_part, rr_part);
    if (bones) {
      rz_part += bone_dot(BR, BZ);
      rr_part += bone_dot(BR, BR);
    }
    const float rz_next = workgroup_sum(rz_part);
    rr = workgroup_sum(rr_part);
    const float beta = rz_next / rz;  // p = z + beta p
    rz = rz_next;
    for (uint k = lid; k < K; k += LANES) {
      vec4 zk[CHUNKS], pk[CHUNKS];
      load_segment(segment(Z, k), zk);
      load_segment(segment(PV, k), pk);
      [[unroll]] for (uint t = 0; t < CHUNKS; ++t) pk[t] = zk[t] + beta * pk[t];
      store_segment(segment(PV, k), pk);
    }
    if (bones && lid == 0u)
      for (uint i = 0; i < NB; ++i) bv[BP][i] = bv[BZ][i] + beta * bv[BP][i];
    sync();
    ++it;
    if (calibrate && lid == 0u) st.pcg_call_iterations = it;  // what was done before any cut
  }
  // Converged, at max_pcg, or broken down (at a residual above float32's rounding: below it a
  // p.q <= 0 is that rounding, and the call has converged) ends the call; a full slice leaves it
  // open; anything else is a loop the driver ended.
  const bool converged = rr <= stop || (breakdown && rr <= 1e-12 * rr0);
  const bool open = !breakdown && !converged && it == last && it < sp.max_pcg;
  if (bones && open) bone_vectors(false, false);
  if (lid == 0u) {
    st.pcg_iterations += it - first;
    st.pcg_resumes += start ? 0u : 1u;
    st.pcg_open = open ? 1u : 0u;
    st.dispatch_pcg_resume[0] = open ? 1u : 0u;
    st.pcg_call_iterations = it;
    st.pcg_rz = rz;
    st.pcg_rr = rr;
    st.pcg_rr0 = rr0;
    st.model_decrease = bx;
    st.pcg_residual = rr0 > 0.0 ? sqrt(rr / rr0) : 0.0;
    const bool ended_well = open || converged || it >= sp.max_pcg;
    st.pcg_stop = stop_before | (ended_well ? 0u : breakdown || isnan(rr) || isinf(rr) ? kPcgBreakdown : kPcgCutShort);
  }
  if (bones && lid == 0u)  // the bones' step, for update.comp
    for (uint i = 0; i < NB; ++i) cg_store(CG_BONES + i, bv[BX][i]);
}
