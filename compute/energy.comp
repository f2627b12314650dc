#version 450
// E at the current (push which = 0) or the trial (which = 1) parameters, one invocation per
// item: a vertex (its overlap pairs: sum_{i<j} |x_i - x_j|^2 = c sum_i |x_i - mean|^2), a
// position or projection constraint (every patch that holds the vertex), an anatomical sample,
// a patch's Tikhonov term. Items beyond the last add nothing. One partial sum per workgroup.
#include "common.glsl"

layout(local_size_x = 64) in;
layout(push_constant) uniform Push { uint which; } pc;

shared float red[16];

void main() {
  const uint slot = pc.which == 0u ? st.cur : 1u - st.cur;
  const uint i = gl_GlobalInvocationID.x;
  const uint C = sp.num_constraints;
  float e = 0.0;
  if (i < V) {
    const uint o0 = owner_offset[i], o1 = owner_offset[i + 1u];
    const uint c = o1 - o0;
    if (c >= 2u) {
      vec3 mean = vec3(0);
      for (uint o = o0; o < o1; ++o) mean += predict(owner_entry[o], slot);
      mean /= float(c);
      float s = 0.0;
      for (uint o = o0; o < o1; ++o) {
        vec3 d = predict(owner_entry[o], slot) - mean;
        s += dot(d, d);
      }
      e = sp.w_overlap * float(c) * s;
    }
  } else if (i < V + C) {
    const Constraint q = constraints[i - V];
    const uint v = q.vertex_kind & ~kProjection;
    const bool projection = (q.vertex_kind & kProjection) != 0u;
    const float lambda = (projection ? sp.w_projection : sp.w_position) * q.weight;
    for (uint o = owner_offset[v]; o < owner_offset[v + 1u]; ++o) {
      vec3 x = predict(owner_entry[o], slot);
      if (projection) {
        vec3 r0, r1;
        vec2 d = project(x, r0, r1) - vec2(q.tx, q.ty);
        e += lambda * dot(d, d);
      } else {
        vec3 d = x - vec3(q.tx, q.ty, q.tz);
        e += lambda * dot(d, d);
      }
    }
  } else if (i < V + C + S) {
    const uint j = i - V - C;
    const uint entry = sample_info[j].x;
    const uint pb = param_base(slot, sample_info[j].y);
    float d;
    vec3 nn;
    vec3 r = anatomy_residual(j, pb, rotate(pb, local_shape(entry, pb)) + translation(pb), d, nn);
    e = sp.w_anatomy * dot(r, r);
  } else if (i < V + C + S + K) {
    const uint k = i - V - C - S;
    const uint pb = param_base(slot, k);
    for (uint m = 0; m < M; ++m) {
      float a = params[pb + 12u + m];
      e += sp.w_tikhonov * inv_variance[k * M + m] * a * a;
    }
  }
  float s = subgroupAdd(e);
  if (subgroupElect()) red[gl_SubgroupID] = s;
  barrier();
  if (gl_LocalInvocationIndex == 0u) {
    float t = 0.0;
    for (uint g = 0; g < gl_NumSubgroups; ++g) t += red[g];
    partials[gl_WorkGroupID.x] = t;
  }
}
