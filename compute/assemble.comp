#version 450
// Gauss-Newton normal equations H = J^T J, g = J^T r at the current parameters, one workgroup
// per 11 x 11 block (N x N in general) so that every block has one owner and no atomics:
//   workgroups 0..K-1: the diagonal block and gradient of patch k: its vertices' overlap pairs
//     (c owners: H += (c-1) w_O P^T P, g += w_O c P^T (x - mean)), the position and projection
//     constraints on its vertices, its anatomical samples, its Tikhonov term;
//   workgroups K..K+P-1: the block of a neighbouring pair (a, b):
//     H_ab = -w_O sum over shared vertices P_a^T P_b, stored at (a, b) and transposed at (b, a).
// P = dx/d(dtheta, dt, dalpha) = [-[R u]x, I, R D] (3 x N), with R <- exp([dtheta]x) R.
#include "common.glsl"

layout(local_size_x = 64) in;

const uint ACC = NN + N;
float acc[ACC];  // this invocation's share: H row-major (diagonal blocks: upper triangle), then g
vec3 Q[N];       // the Jacobian columns of one prediction
vec3 Qb[N];
shared float red[16][ACC];

// Q = P at entry e with parameters pb; returns x.
vec3 jacobian(uint e, uint pb) {
  vec3 u = local_shape(e, pb);
  vec3 y = rotate(pb, u);
  for (uint c = 0; c < 3u; ++c) {  // column c of -[y]x is e_c x y
    const vec3 ec = vec3(c == 0u, c == 1u, c == 2u);
    Q[c] = cross(ec, y);
    Q[3u + c] = ec;
  }
  for (uint m = 0; m < M; ++m) Q[6u + m] = rotate(pb, entry_modes[e * M + m].xyz);
  return y + translation(pb);
}

// H += s Q^T Q, g += Q^T r (upper triangle).
void add_isotropic(float s, vec3 r) {
  for (uint j = 0; j < N; ++j) {
    for (uint k = j; k < N; ++k) acc[j * N + k] += s * dot(Q[j], Q[k]);
    acc[NN + j] += dot(Q[j], r);
  }
}

// H += Q^T W Q, g += Q^T r (upper triangle).
void add_weighted(mat3 W, vec3 r) {
  for (uint k = 0; k < N; ++k) {
    vec3 wq = W * Q[k];
    for (uint j = 0; j <= k; ++j) acc[j * N + k] += dot(Q[j], wq);
  }
  for (uint j = 0; j < N; ++j) acc[NN + j] += dot(Q[j], r);
}

void diagonal_block(uint k, uint lid) {
  const uint cur = st.cur;
  const uvec4 info = patch_info[k];
  const uint pb = param_base(cur, k);
  const float wo = sp.w_overlap;
  if (wo > 0.0) {
    for (uint i = lid; i < info.y; i += 64u) {
      const uint e = info.x + i;
      const uint v = entry_info[e].x;
      const uint o0 = owner_offset[v], o1 = owner_offset[v + 1u];
      const uint c = o1 - o0;
      if (c < 2u) continue;
      vec3 x = jacobian(e, pb);
      vec3 mean = vec3(0);
      for (uint o = o0; o < o1; ++o) mean += predict(owner_entry[o], cur);
      mean /= float(c);
      add_isotropic(wo * float(c - 1u), wo * float(c) * (x - mean));
    }
  }
  // Constraints: every one is scanned, the ones on this patch's vertices kept (few per solve).
  for (uint q = lid; q < sp.num_constraints; q += 64u) {
    const Constraint cs = constraints[q];
    const uint v = cs.vertex_kind & ~kProjection;
    const bool projection = (cs.vertex_kind & kProjection) != 0u;
    const float lambda = (projection ? sp.w_projection : sp.w_position) * cs.weight;
    if (lambda == 0.0) continue;
    for (uint o = owner_offset[v]; o < owner_offset[v + 1u]; ++o) {
      const uint e = owner_entry[o];
      if (entry_info[e].y != k) continue;
      vec3 x = jacobian(e, pb);
      if (projection) {
        vec3 r0, r1;
        vec2 d = project(x, r0, r1) - vec2(cs.tx, cs.ty);
        // J = s dp P: H += P^T (lambda dp^T dp) P, g += P^T lambda dp^T d
        mat3 W = lambda * (outerProduct(r0, r0) + outerProduct(r1, r1));
        add_weighted(W, lambda * (d.x * r0 + d.y * r1));
      } else {
        add_isotropic(lambda, lambda * (x - vec3(cs.tx, cs.ty, cs.tz)));
      }
    }
  }
  const float wa = sp.w_anatomy;
  if (wa > 0.0) {
    for (uint j = info.z + lid; j < info.z + info.w; j += 64u) {
      vec3 x = jacobian(sample_info[j].x, pb);
      float d;
      vec3 nn;
      vec3 r = anatomy_residual(j, pb, x, d, nn);
      // The target moves with alpha: d(b + B a + d(a) (n + N a))/d a_m = B_m + (n + N a) dd_m + d N_m.
      for (uint m = 0; m < M; ++m)
        Q[6u + m] -= sample_dpoint(j, m) + nn * sample_dthickness(j, m) + d * sample_dnormal(j, m);
      add_isotropic(wa, wa * r);
    }
  }
}

void pair_block(uint p, uint lid) {
  const uint cur = st.cur;
  const uvec4 info = pair_info[p];
  const uint pa = param_base(cur, info.x), pbb = param_base(cur, info.y);
  for (uint i = lid; i < info.w; i += 64u) {
    const uvec2 s = pair_shared[info.z + i];
    jacobian(s.y, pbb);
    for (uint j = 0; j < N; ++j) Qb[j] = Q[j];
    jacobian(s.x, pa);
    for (uint j = 0; j < N; ++j)
      for (uint k = 0; k < N; ++k) acc[j * N + k] += dot(Q[j], Qb[k]);
  }
}

void main() {
  const uint lid = gl_LocalInvocationIndex;
  const uint g = gl_WorkGroupID.x;
  for (uint i = 0; i < ACC; ++i) acc[i] = 0.0;
  if (g < K) diagonal_block(g, lid);
  else pair_block(g - K, lid);
  for (uint i = 0; i < ACC; ++i) {
    float s = subgroupAdd(acc[i]);
    if (subgroupElect()) red[gl_SubgroupID][i] = s;
  }
  barrier();
  for (uint i = lid; i < ACC; i += 64u) {
    float t = 0.0;
    for (uint sg = 0; sg < gl_NumSubgroups; ++sg) t += red[sg][i];
    if (g < K) {
      const uint base = g * NN;
      if (i >= NN) {
        const uint m = i - NN;
        if (m >= 6u) {  // Tikhonov: r = sqrt(w_T / var) alpha
          const uint pb = param_base(st.cur, g);
          t += sp.w_tikhonov * inv_variance[g * M + m - 6u] * params[pb + 12u + m - 6u];
        }
        gradient[g * N + m] = t;
        continue;
      }
      const uint r = i / N, c = i % N;
      if (r > c) continue;
      if (r == c && r >= 6u) t += sp.w_tikhonov * inv_variance[g * M + r - 6u];
      blocks[base + r * N + c] = t;
      blocks[base + c * N + r] = t;
    } else if (i < NN) {
      const uint p = g - K;
      const uint r = i / N, c = i % N;
      t *= -sp.w_overlap;
      blocks[(K + 2u * p) * NN + r * N + c] = t;       // (a, b)
      blocks[(K + 2u * p + 1u) * NN + c * N + r] = t;  // (b, a) = (a, b)^T
    }
  }
}
