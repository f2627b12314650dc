#version 450
// With the bones as unknowns, W = D^-1 B per patch (one workgroup each): D_k^-1 the inverse
// damped diagonal block from precondition.comp, B_k the border from assemble_bones. The PCG's
// preconditioner keeps the border through W (docs/design.md#bone-inference).
#include "common.glsl"

layout(binding = kTexelMinv) uniform samplerBuffer minv4;  // the shape of H's blocks

void main() {
  const uint k = gl_WorkGroupID.x, lid = gl_LocalInvocationIndex;
  if (st.done != 0u || !bones_active()) return;
  for (uint t = lid; t < N * NBP; t += LANES) {  // the padding: zeros times B's zeros
    const uint l = t / NBP, i = t % NBP;
    float w = 0.0;
    [[unroll]] for (uint c = 0; c < NP / 4u; ++c) {
      const vec4 m = texelFetch(minv4, int((k * BS + l * NP) / 4u + c));
      [[unroll]] for (uint q = 0; q < 4u; ++q)
        if (4u * c + q < N) w += m[q] * bone_float(BW_BORDER + (k * N + 4u * c + q) * NBP + i);
    }
    bones[BW_W + (k * N + l) * NBP + i] = w;
  }
}
