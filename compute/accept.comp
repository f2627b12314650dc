#version 450
// The Gauss-Newton driver, decided on the device (one workgroup). Push mode:
//   0 begin: reset the counters, Levenberg mu = 1e-4, and the indirect dispatch sizes;
//   1 initial: E = sum of the energy partials at the current parameters;
//   2 accept: E_trial from the partials; accept (swap slots, mu /= 3) when it did not rise,
//     reject (mu *= 8) otherwise; stop on a small relative decrease, a tiny E, the iteration
//     cap, or 10 rejections in a row. Then the next step's dispatch sizes: 0 once done.
// The same rules as the CPU reference (engine/solver/gauss_newton.cc).
#include "common.glsl"

layout(local_size_x = 256) in;
layout(push_constant) uniform Push { uint mode; } pc;

shared float red[64];

uint energy_groups() { return (V + sp.num_constraints + S + K + 63u) / 64u; }

void set_dispatch() {
  const bool live = st.done == 0u;
  st.dispatch_assemble[0] = live && st.need_assembly != 0u ? K + P : 0u;
  st.dispatch_energy[0] = live ? energy_groups() : 0u;
  st.dispatch_one[0] = live ? 1u : 0u;
  st.dispatch_assemble[1] = 1u; st.dispatch_assemble[2] = 1u;
  st.dispatch_energy[1] = 1u; st.dispatch_energy[2] = 1u;
  st.dispatch_one[1] = 1u; st.dispatch_one[2] = 1u;
}

void main() {
  const uint lid = gl_LocalInvocationIndex;
  if (pc.mode == 0u) {
    if (lid == 0u) {
      st.e_initial = 0.0; st.e_current = 0.0; st.e_trial = 0.0;
      st.gn_iterations = 0u; st.pcg_iterations = 0u;
      st.done = 0u; st.steps = 0u; st.accepted = 0u; st.attempts = 0u;
      st.mu = 1e-4; st.need_assembly = 1u;
      set_dispatch();
    }
    return;
  }
  if (st.done != 0u) return;
  const uint groups = energy_groups();
  float e = 0.0;
  for (uint g = lid; g < groups; g += 256u) e += partials[g];
  float s = subgroupAdd(e);
  if (subgroupElect()) red[gl_SubgroupID] = s;
  barrier();
  if (lid != 0u) return;
  float E = 0.0;
  for (uint g = 0; g < gl_NumSubgroups; ++g) E += red[g];
  if (pc.mode == 1u) {
    st.e_initial = E;
    st.e_current = E;
    if (isnan(E) || isinf(E)) st.done = 1u;
  } else {
    st.steps += 1u;
    if (st.need_assembly != 0u) st.gn_iterations += 1u;
    st.e_trial = E;
    const float before = st.e_current;
    if (!isnan(E) && !isinf(E) && E <= before) {
      const float decrease = (before - E) / max(before, 1e-30);
      st.cur = 1u - st.cur;
      st.e_current = E;
      st.accepted += 1u;
      st.mu = max(st.mu / 3.0, 1e-8);
      st.attempts = 0u;
      st.need_assembly = 1u;
      if (decrease < sp.rel_tol || E <= sp.abs_tol || st.gn_iterations >= sp.max_gn) st.done = 1u;
    } else {
      st.mu *= 8.0;
      st.attempts += 1u;
      st.need_assembly = 0u;
      if (st.attempts >= 10u) st.done = 1u;
    }
  }
  set_dispatch();
}
