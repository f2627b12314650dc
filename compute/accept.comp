#version 450
// The Gauss-Newton driver, decided on the device (one workgroup). Push mode:
//   kAcceptBegin: reset the counters, Levenberg mu = lm_initial_mu, the indirect dispatch sizes;
//   kAcceptInitial: E = sum of the energy partials at the current parameters;
//   kAcceptStep: E_trial from the partials; accept (swap slots, mu = max(mu / lm_decrease,
//     lm_min_mu)) when it did not rise, reject (mu *= lm_increase) otherwise; stop on a small
//     relative decrease of a step taken at mu <= kConvergedMu, a tiny E, the iteration cap,
//     lm_max_rejections rejections in a row, a rise within float rounding (below the
//     relative tolerance), or a step at mu <= kConvergedMu whose model decrease (pcg.comp) is
//     below the relative tolerance, kept or not. Then the next step's dispatch sizes: 0 once
//     done.
// The same rules and schedule as the CPU reference (engine/solver/gauss_newton.cc,
// docs/design.md#levenberg); the host writes the schedule into the settings block per solve.
#include "common.glsl"

layout(push_constant) uniform Push { uint mode; } pc;

// Energy partial sums: one per patch (predict.comp), one per kVertexGroup vertices (vertex.comp).
uint energy_groups() { return K + VERTEX_GROUPS; }

void set_dispatch() {
  const bool live = st.done == 0u;
  const bool assemble = live && st.need_assembly != 0u;
  st.dispatch_diag[0] = assemble ? K : 0u;
  st.dispatch_pairs[0] = assemble ? (K + P + LANES - 1u) / LANES : 0u;  // assemble_pairs has these lanes too
  st.dispatch_patches[0] = live ? K : 0u;
  st.dispatch_vertices[0] = live ? VERTEX_GROUPS : 0u;
  st.dispatch_one[0] = live ? 1u : 0u;
  st.dispatch_final[0] = live ? 0u : VERTEX_GROUPS;
  st.dispatch_patch_groups[0] = live ? (K + LANES - 1u) / LANES : 0u;  // precondition has these lanes too
  // The bones' kernels (bone_rows has these lanes too), only with the bones as unknowns.
  const bool bones = bones_active();
  st.dispatch_bone_rows[0] = assemble && bones ? (S + LANES - 1u) / LANES : 0u;
  st.dispatch_bone_border[0] = assemble && bones ? K : 0u;
  st.dispatch_bone_schur[0] = live && bones ? K : 0u;
  st.dispatch_bone_corner[0] = live && bones ? NB : 0u;
  st.dispatch_pcg_resume[0] = 0u;  // pcg opens it
  for (uint i = 1; i < 3u; ++i) {
    st.dispatch_bone_rows[i] = 1u;
    st.dispatch_bone_border[i] = 1u;
    st.dispatch_bone_schur[i] = 1u;
    st.dispatch_bone_corner[i] = 1u;
    st.dispatch_final[i] = 1u;
    st.dispatch_diag[i] = 1u;
    st.dispatch_pairs[i] = 1u;
    st.dispatch_patches[i] = 1u;
    st.dispatch_vertices[i] = 1u;
    st.dispatch_one[i] = 1u;
    st.dispatch_patch_groups[i] = 1u;
    st.dispatch_pcg_resume[i] = 1u;
  }
}

void main() {
  const uint lid = gl_LocalInvocationIndex;
  if (pc.mode == kAcceptBegin) {
    if (lid == 0u) {
      st.e_initial = 0.0; st.e_current = 0.0; st.e_trial = 0.0;
      st.gn_iterations = 0u; st.pcg_iterations = 0u; st.pcg_residual = 0.0; st.pcg_stop = 0u;
      st.pcg_open = 0u; st.pcg_resumes = 0u;
      st.done = 0u; st.steps = 0u; st.accepted = 0u; st.attempts = 0u;
      st.mu = sp.lm_initial_mu; st.need_assembly = 1u;
      set_dispatch();
    }
    return;
  }
  if (st.done != 0u) return;
  const uint groups = energy_groups();
  float e = 0.0;
  for (uint g = lid; g < groups; g += LANES) e += partials[g];
  const float E = workgroup_sum(e);
  if (lid != 0u) return;
  if (pc.mode == kAcceptInitial) {
    st.e_initial = E;
    st.e_current = E;
    if (isnan(E) || isinf(E)) st.done = 1u;
  } else {
    st.steps += 1u;
    if (st.need_assembly != 0u) st.gn_iterations += 1u;
    st.e_trial = E;
    const float before = st.e_current;
    const bool undamped = st.mu <= kConvergedMu;  // a step shortened by damping is not convergence
    // Near the minimum a float E moves by its rounding from one parameter set to the next
    // (up to ~1.5e-5 of E, docs/design.md#solver), so the observed change of a step can
    // be noise either way; the model's own price of the step is not. An undamped step that the
    // model prices below the tolerance ends the solve, whether its trial E came out a little
    // lower (kept) or a little higher (the current parameters stay).
    const bool negligible = undamped && st.model_decrease < sp.rel_tol * max(before, 1e-30);
    if (!isnan(E) && !isinf(E) && E <= before) {
      const float decrease = (before - E) / max(before, 1e-30);
      st.cur = 1u - st.cur;
      st.e_current = E;
      st.accepted += 1u;
      st.mu = max(st.mu / sp.lm_decrease, sp.lm_min_mu);
      st.attempts = 0u;
      st.need_assembly = 1u;
      if ((undamped && decrease < sp.rel_tol) || negligible || E <= sp.abs_tol || st.gn_iterations >= sp.max_gn) st.done = 1u;
    } else {
      st.mu *= sp.lm_increase;
      st.attempts += 1u;
      st.need_assembly = 0u;
      // A rise within the relative tolerance is float32 rounding of E (the host floors the
      // tolerance at that resolution): converged, not worth more damped retries.
      const bool noise = undamped && !isnan(E) && !isinf(E) && E - before <= sp.rel_tol * max(before, 1e-30);
      if (st.attempts >= sp.lm_max_rejections || noise || negligible) st.done = 1u;
    }
  }
  set_dispatch();
}
