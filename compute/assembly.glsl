// Shared by the two assembly kernels: one invocation's share of an N x N block (row-major)
// and of the gradient, and its reduction over the workgroup.
#extension GL_EXT_control_flow_attributes : require

const uint ACC = NN + N;
float acc[ACC];
vec3 Q[N];  // the Jacobian columns of one prediction: P = dx/d(dtheta, dt, dalpha)
shared float red[ACC];  // the workgroup's sum, when it has several subgroups

// Q = [-[y]x, I, R D] at entry e with y = R u (the prediction minus t).
void jacobian(uint e, vec3 y, mat3 R) {
  [[unroll]] for (uint c = 0; c < 3u; ++c) {  // column c of -[y]x is e_c x y
    const vec3 ec = vec3(c == 0u, c == 1u, c == 2u);
    Q[c] = cross(ec, y);
    Q[3u + c] = ec;
  }
  [[unroll]] for (uint m = 0; m < M; ++m) Q[6u + m] = R * entry_mode(e, m);
}

// Q of sample j's prediction x (entry e) and its unweighted E_A residual at the parameters of
// `slot`, d its soft-tissue thickness. The target moves with alpha, so the mode columns lose
// d(b + B a + d(a) (n + N a))/d a_m = B_m + (n + N a) dd_m + d N_m.
vec3 anatomy_jacobian(uint j, uint slot, uint e, PatchState ps, vec3 x, out float d) {
  jacobian(e, x - ps.t, ps.R);
  vec3 nn;
  const vec3 r = anatomy_residual(j, slot, ps, x, d, nn);
  [[unroll]] for (uint m = 0; m < M; ++m)
    Q[6u + m] -= sample_dpoint(j, m) + nn * sample_dthickness(j, m) + d * sample_dnormal(j, m);
  return r;
}

// The loops below have constant bounds and test the triangle inside: Mesa's NIR unrolls a
// loop nest only from its innermost loop out, so an inner loop starting at the outer index
// (k = j) stays a loop, and acc and Q, indexed by it, go to scratch memory as arrays, each
// access a loop over the SIMD lanes on lavapipe (docs/performance.md#triangular-loops).

// H += s Q^T Q, g += Q^T r (upper triangle of H).
void add_isotropic(float s, vec3 r) {
  [[unroll]] for (uint j = 0; j < N; ++j) {
    [[unroll]] for (uint k = 0; k < N; ++k)
      if (k >= j) acc[j * N + k] += s * dot(Q[j], Q[k]);
    acc[NN + j] += dot(Q[j], r);
  }
}

// H += Q^T W Q, g += Q^T r (upper triangle of H).
void add_weighted(mat3 W, vec3 r) {
  [[unroll]] for (uint k = 0; k < N; ++k) {
    const vec3 wq = W * Q[k];
    [[unroll]] for (uint j = 0; j < N; ++j)
      if (j <= k) acc[j * N + k] += dot(Q[j], wq);
  }
  [[unroll]] for (uint j = 0; j < N; ++j) acc[NN + j] += dot(Q[j], r);
}

void clear_acc() {
  [[unroll]] for (uint i = 0; i < ACC; ++i) acc[i] = 0.0;
}

// acc summed over the workgroup, in invocation 0 (and every invocation of its subgroup).
// Whatever the subgroups' size and number (gl_NumSubgroups, not an assumed width): each
// subgroup in turn adds its sum into one shared array, so its size is ACC whatever the
// workgroup (a slot per subgroup would be ACC per subgroup: 33 KB at 64 of them).
void reduce_acc() {
  if (LANES == 1u) return;
  [[unroll]] for (uint i = 0; i < ACC; ++i) acc[i] = subgroupAdd(acc[i]);
  if (gl_NumSubgroups == 1u) return;  // one subgroup: done
  barrier();  // the last call's reader is done with red
  for (uint g = 0; g < gl_NumSubgroups; ++g) {
    if (gl_SubgroupID == g && subgroupElect())
      for (uint i = 0; i < ACC; ++i) red[i] = (g == 0u ? 0.0 : red[i]) + acc[i];
    memoryBarrierShared();
    barrier();
  }
  if (gl_LocalInvocationIndex == 0u)
    for (uint i = 0; i < ACC; ++i) acc[i] = red[i];
}

// How store_block reads acc's N x N block.
const uint kAsIs = 0u, kTransposed = 1u, kFromUpper = 2u;  // kFromUpper: symmetric, from r <= c

// acc's block into H's block `dst` as NP / 4 vec4 stores per row (the padding zero).
void store_block(uint dst, uint how) {
  [[unroll]] for (uint r = 0; r < N; ++r)
    [[unroll]] for (uint t = 0; t < NP / 4u; ++t) {
      vec4 row = vec4(0);
      [[unroll]] for (uint i = 0; i < 4u; ++i) {
        const uint c = 4u * t + i;
        const bool swap = how == kTransposed || (how == kFromUpper && c < r);
        row[i] = c < N ? (swap ? acc[c * N + r] : acc[r * N + c]) : 0.0;
      }
      imageStore(blocks_rw, int((dst * BS + r * NP) / 4u + t), row);
    }
}

// The overlap's block between patches a and b, rows a's unknowns and columns b's, from moment
// record `rec` (device_layout.h: X_ij, ga, gb, n over the record's vertex pairs with weights s):
//   acc += scale sum s P_a^T P_b,   P = [-[y]x, I, R D], y = R u, u = sum_i beta_i w^i.
// Every sum is a contraction of the moments with the parameters: with B_ij = R_b X_ij R_a^T,
//   sum y_b y_a^T = S = sum_ij beta_b,i beta_a,j B_ij
//   rot-rot   (tr S) I - S                         (-[y_a]x)^T(-[y_b]x) = (y_a.y_b) I - y_b y_a^T
//   rot-trans (e_c x Y_a)_d,  trans-rot (e_c x Y_b)_d,  Y = R sum_i beta_i g_i;  trans-trans n I
//   rot-mode n   sum_j beta_a,j axial(B_(n+1)j)   (e_c x y_a).(R_b D_bn) = e_c.(y_a x R_b D_bn)
//   mode m-rot  -sum_i beta_b,i axial(B_i(m+1))
//   trans-mode n (R_b gb_(n+1)),  mode m-trans (R_a ga_(m+1)),  mode m-mode n tr B_(n+1)(m+1)
// where axial(A) is the vector v with v x . = A - A^T over 2 (sum y x z = axial(sum z y^T)).
// 3 (M + 1)^2 + 2 (M + 1) + 1 vec4 fetches per record instead of N^2 products per vertex
// (docs/design.md#overlap-moments).
vec4 moment4(uint i) { return texelFetch(moments_t, int(i)); }
vec3 axial(mat3 A) { return vec3(A[1][2] - A[2][1], A[2][0] - A[0][2], A[0][1] - A[1][0]); }  // A[col][row]

void add_overlap_block(uint rec, PatchState a, PatchState b, float scale) {
  const uint L = M + 1u, MS4 = 3u * L * L + 2u * L + 1u;  // vec4s per record
  const uint base = rec * MS4, GA = base + 3u * L * L, GB = GA + L;
  const mat3 RaT = transpose(a.R);
  mat3 S = mat3(0);
  [[unroll]] for (uint i = 0; i < L; ++i) {
    const float bi = i == 0u ? 1.0 : b.alpha[i - 1u];
    [[unroll]] for (uint j = 0; j < L; ++j) {
      const float aj = j == 0u ? 1.0 : a.alpha[j - 1u];
      const uint x = base + 3u * (i * L + j);
      // X from its rows; GLSL's mat3(v0, v1, v2) takes columns, so transpose.
      const mat3 X = transpose(mat3(moment4(x).xyz, moment4(x + 1u).xyz, moment4(x + 2u).xyz));
      const mat3 B = b.R * X * RaT;
      S += (bi * aj) * B;
      const vec3 ax = axial(B);
      if (i > 0u)
        [[unroll]] for (uint c = 0; c < 3u; ++c) acc[c * N + 5u + i] += scale * aj * ax[c];
      if (j > 0u)
        [[unroll]] for (uint d = 0; d < 3u; ++d) acc[(5u + j) * N + d] -= scale * bi * ax[d];
      if (i > 0u && j > 0u) acc[(5u + j) * N + 5u + i] += scale * (B[0][0] + B[1][1] + B[2][2]);
    }
  }
  vec3 ua = vec3(0), ub = vec3(0);
  [[unroll]] for (uint i = 0; i < L; ++i) {
    const vec3 ga = moment4(GA + i).xyz, gb = moment4(GB + i).xyz;
    ua += (i == 0u ? 1.0 : a.alpha[i - 1u]) * ga;
    ub += (i == 0u ? 1.0 : b.alpha[i - 1u]) * gb;
    if (i > 0u) {
      const vec3 ta = a.R * ga, tb = b.R * gb;
      [[unroll]] for (uint c = 0; c < 3u; ++c) {
        acc[(3u + c) * N + 5u + i] += scale * tb[c];  // trans-mode
        acc[(5u + i) * N + 3u + c] += scale * ta[c];  // mode-trans
      }
    }
  }
  const vec3 Ya = a.R * ua, Yb = b.R * ub;
  const float n = moment4(GB + L).x, trS = S[0][0] + S[1][1] + S[2][2];
  [[unroll]] for (uint c = 0; c < 3u; ++c) {
    const vec3 ec = vec3(c == 0u, c == 1u, c == 2u);
    const vec3 ra = cross(ec, Ya), rb = cross(ec, Yb);
    [[unroll]] for (uint d = 0; d < 3u; ++d) {
      acc[c * N + d] += scale * ((c == d ? trS : 0.0) - S[d][c]);  // S[d][c]: row c, column d
      acc[c * N + 3u + d] += scale * ra[d];
      acc[(3u + d) * N + c] += scale * rb[d];
    }
    acc[(3u + c) * N + 3u + c] += scale * n;
  }
}
