#version 450
// Gauss-Newton normal equations at the current parameters, diagonal part: one workgroup per
// patch k writes its N x N block of H = J^T J and its part of g = J^T r, from
//   its vertices' overlap pairs: c owners of a vertex with mean m give
//     H += w_O (c - 1) P^T P  (from the patch's moments, by assemble_pairs: block K + 2P + k),
//     g += w_O c P^T (x - m)  (a pass over its vertices: only this needs the means);
//   the position / projection constraints on its vertices, its anatomical samples, and its
//   Tikhonov term (diagonal). P = [-[R u]x, I, R D] for R <- exp([dtheta]x) R.
// The neighbour blocks are assemble_pairs.comp; each block has one owner, so no atomics.
#include "common.glsl"
#include "assembly.glsl"

void main() {
  const uint k = gl_WorkGroupID.x, lid = gl_LocalInvocationIndex;
  const uint cur = st.cur;
  const PatchState ps = load_patch(cur, k);
  const uvec4 info = patch_info[k];
  const mat4 VP = sp.view_projection;
  const float wo = sp.w_overlap, wa = sp.w_anatomy, wp = sp.w_position, wm = sp.w_projection;
  clear_acc();
  for (uint i = lid; i < info.y; i += LANES) {
    const uint e = info.x + i;
    const vec4 vm = vertex_mean_of(cur * V + entry_info(e).x);
    const vec3 x = load_x(cur, e), y = x - ps.t;
    const float c = vm.w;
    const vec3 r = c >= 2.0 ? wo * c * (x - vm.xyz) : vec3(0);
    // g += P^T r: (e_c x y).r = (y x r)_c, r, (R D_m).r
    const vec3 yr = cross(y, r), rl = transpose(ps.R) * r;
    [[unroll]] for (uint j = 0; j < 3u; ++j) {
      acc[NN + j] += yr[j];
      acc[NN + 3u + j] += r[j];
    }
    for (uint m = 0; m < M; ++m) acc[NN + 6u + m] += dot(entry_mode(e, m), rl);
  }
  const uint t0 = terms[k], t1 = terms[k + 1u];
  for (uint q = t0 + lid; q < t1; q += LANES) {
    const uint e = info.x + terms[K + 1u + 2u * q];
    const Constraint cs = constraints[terms[K + 2u + 2u * q]];
    const vec3 x = load_x(cur, e);
    jacobian(e, x - ps.t, ps.R);
    // Both kinds computed, one kept (lavapipe runs both sides of a branch anyway):
    // position: H += l P^T P, g += l P^T (x - p); projection: J = sqrt(l) dp P.
    // A mirrored projection: of M x (M = diag(-1, 1, 1)), d/dx = d proj / d x' M.
    const bool mirror = (cs.vertex_kind & kMirrorBit) != 0u;
    vec3 r0, r1;
    const vec2 d = project(VP, mirror ? vec3(-x.x, x.y, x.z) : x, r0, r1) - vec2(cs.tx, cs.ty);
    if (mirror) {
      r0.x = -r0.x;
      r1.x = -r1.x;
    }
    const bool projection = (cs.vertex_kind & kProjectionBit) != 0u;
    const float l = cs.weight * (projection ? wm : wp);
    const mat3 W = projection ? l * (outerProduct(r0, r0) + outerProduct(r1, r1)) : mat3(l);
    add_weighted(W, projection ? l * (d.x * r0 + d.y * r1) : l * (x - vec3(cs.tx, cs.ty, cs.tz)));
  }
  for (uint j = info.z + lid; j < info.z + info.w; j += LANES) {
    const uint e = sample_info(j).x;
    float d;
    const vec3 r = anatomy_jacobian(j, cur, e, ps, load_x(cur, e), d);
    const float w = wa * sample_weight(j);
    add_isotropic(w, w * r);
  }
  reduce_acc();
  if (lid != 0u) return;
  // The overlap part of the block, which assemble_pairs wrote (upper triangle; rows NP apart).
  [[unroll]] for (uint r = 0; r < N; ++r)
    [[unroll]] for (uint t = 0; t < NP / 4u; ++t) {
      const vec4 h = texelFetch(blocks4, int(((K + 2u * P + k) * BS + r * NP) / 4u + t));
      [[unroll]] for (uint i = 0; i < 4u; ++i) {
        const uint c = 4u * t + i;
        if (c >= r && c < N) acc[r * N + c] += h[i];
      }
    }
  // The Tikhonov term on the diagonal (r = sqrt(w_T / var) alpha), then g and the block.
  [[unroll]] for (uint m = 0; m < M; ++m) {
    const uint r = 6u + m;
    const float tik = sp.w_tikhonov * inv_variance[k * M + m];
    acc[r * N + r] += tik;
    acc[NN + r] += tik * ps.alpha[m];
  }
  [[unroll]] for (uint r = 0; r < N; ++r) gradient[k * N + r] = acc[NN + r];
  store_block(k, kFromUpper);
}
