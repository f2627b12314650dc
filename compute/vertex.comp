#version 450
// Per face vertex at the current (push which = 0) or the trial (1) parameters: the mean of its
// patches' predictions and their number (stored for the assembly's overlap gradient), and its
// overlap energy w_O sum_{i<j} |x_i - x_j|^2 = w_O c sum_i |x_i - mean|^2. One partial sum per
// workgroup of kVertexGroup vertices: partials[K + group].
#include "common.glsl"

layout(push_constant) uniform Push { uint which; } pc;

void main() {
  const uint slot = pc.which == kSlotCurrent ? st.cur : 1u - st.cur;
  const uint lid = gl_LocalInvocationIndex;
  float en = 0.0;
  for (uint t = lid; t < kVertexGroup; t += LANES) {
    const uint v = min(gl_WorkGroupID.x * kVertexGroup + t, V - 1u);
    const bool valid = gl_WorkGroupID.x * kVertexGroup + t < V;
    const uint o0 = owner_offset(v), o1 = owner_offset(v + 1u);
    // One pass over the owners, shifted by the first one's prediction x0 so that the sum of
    // squares does not cancel in float32: with d_i = x_i - x0,
    //   mean = x0 + sum d_i / c,  sum |x_i - mean|^2 = sum |d_i|^2 - |sum d_i|^2 / c.
    // (Two passes, the mean first, fetched every prediction twice.)
    const float c = float(o1 - o0);
    vec3 x0 = vec3(0);  // fetched under the test: owner o0 is the next vertex's, or none, when c = 0
    if (o1 > o0) x0 = load_x(slot, owner_entry(o0));
    vec3 sd = vec3(0);
    float sdd = 0.0;
    for (uint o = o0 + 1u; o < o1; ++o) {
      const vec3 d = load_x(slot, owner_entry(o)) - x0;
      sd += d;
      sdd += dot(d, d);
    }
    const vec3 mean = x0 + sd / max(c, 1.0);
    const float s = max(sdd - dot(sd, sd) / max(c, 1.0), 0.0);
    if (valid) vertex_mean[slot * V + v] = vec4(mean, c);
    en += valid ? sp.w_overlap * c * s : 0.0;
  }
  en = workgroup_sum(en);
  if (lid == 0u) partials[K + gl_WorkGroupID.x] = en;
}
