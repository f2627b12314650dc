#version 450
// The displayed face: each vertex the blend-weighted mean of its patches' predictions at the
// current parameters, x_v = sum_k w_vk (R_k u_vk + t_k), into the vertex buffer's positions.
#include "common.glsl"

void vertex(uint v) {
  const uint cur = st.cur;
  vec3 x = vec3(0);
  for (uint o = owner_offset(v); o < owner_offset(v + 1u); ++o) {
    const uint e = owner_entry(o);
    x += entry_mean(e).w * load_x(cur, e);
  }
  face[v].position = vec4(x, 1.0);
}

void main() {  // kVertexGroup vertices per workgroup
  for (uint t = gl_LocalInvocationIndex; t < kVertexGroup; t += LANES) {
    const uint v = gl_WorkGroupID.x * kVertexGroup + t;
    if (v < V) vertex(v);
  }
}
