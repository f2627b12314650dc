// Shared by the two assembly kernels: one invocation's share of an N x N block (row-major)
// and of the gradient, and its reduction over the workgroup.
#extension GL_EXT_control_flow_attributes : require

const uint ACC = NN + N;
float acc[ACC];
vec3 Q[N];  // the Jacobian columns of one prediction: P = dx/d(dtheta, dt, dalpha)
shared float red[16][ACC];  // per subgroup, when the workgroup has several

// Q = [-[y]x, I, R D] at entry e with y = R u (the prediction minus t).
void jacobian(uint e, vec3 y, mat3 R) {
  [[unroll]] for (uint c = 0; c < 3u; ++c) {  // column c of -[y]x is e_c x y
    const vec3 ec = vec3(c == 0u, c == 1u, c == 2u);
    Q[c] = cross(ec, y);
    Q[3u + c] = ec;
  }
  [[unroll]] for (uint m = 0; m < M; ++m) Q[6u + m] = R * entry_mode(e, m);
}

// H += s Q^T Q, g += Q^T r (upper triangle of H).
void add_isotropic(float s, vec3 r) {
  [[unroll]] for (uint j = 0; j < N; ++j) {
    [[unroll]] for (uint k = j; k < N; ++k) acc[j * N + k] += s * dot(Q[j], Q[k]);
    acc[NN + j] += dot(Q[j], r);
  }
}

// H += Q^T W Q, g += Q^T r (upper triangle of H).
void add_weighted(mat3 W, vec3 r) {
  [[unroll]] for (uint k = 0; k < N; ++k) {
    const vec3 wq = W * Q[k];
    [[unroll]] for (uint j = 0; j <= k; ++j) acc[j * N + k] += dot(Q[j], wq);
  }
  [[unroll]] for (uint j = 0; j < N; ++j) acc[NN + j] += dot(Q[j], r);
}

void clear_acc() {
  [[unroll]] for (uint i = 0; i < ACC; ++i) acc[i] = 0.0;
}

// acc summed over the workgroup, in invocation 0 (and every invocation of its subgroup).
void reduce_acc() {
  if (LANES == 1u) return;
  [[unroll]] for (uint i = 0; i < ACC; ++i) acc[i] = subgroupAdd(acc[i]);
  if (LANES <= SUBGROUP) return;  // one subgroup: done
  if (subgroupElect())
    [[unroll]] for (uint i = 0; i < ACC; ++i) red[gl_SubgroupID][i] = acc[i];
  barrier();
  if (gl_LocalInvocationIndex == 0u)
    for (uint i = 0; i < ACC; ++i) {
      float t = 0.0;
      for (uint g = 0; g < gl_NumSubgroups; ++g) t += red[g][i];
      acc[i] = t;
    }
}
