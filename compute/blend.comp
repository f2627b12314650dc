#version 450
// The displayed face: each vertex the blend-weighted mean of its patches' predictions at the
// current parameters, x_v = sum_k w_vk (R_k u_vk + t_k), into the vertex buffer's positions.
#include "common.glsl"

layout(local_size_x = 64) in;

void main() {
  const uint v = gl_GlobalInvocationID.x;
  if (v >= V) return;
  const uint cur = st.cur;
  vec3 x = vec3(0);
  for (uint o = owner_offset[v]; o < owner_offset[v + 1u]; ++o) {
    const uint e = owner_entry[o];
    x += entry_mean[e].w * predict(e, cur);
  }
  face[v].position = vec4(x, 1.0);
}
