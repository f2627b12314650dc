// Shared by every kernel of the Vulkan solver: the model's sizes (specialization constants),
// the buffers (one descriptor set, binding i = buffer i everywhere) and the patch prediction
// x = R (U + D alpha) + t. Float32 throughout. Shapes: K patches, V face vertices, E patch
// entries (a patch's local vertices, all patches concatenated), S anatomical samples, P
// neighbouring patch pairs, M modes, N = 6 + M unknowns per patch (d theta, d t, d alpha).
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_EXT_control_flow_attributes : require

#include "shader_interface.h"

layout(constant_id = kSpecModes) const uint M = 5;
layout(constant_id = kSpecPatches) const uint K = 1;
layout(constant_id = kSpecVertices) const uint V = 1;
layout(constant_id = kSpecSamples) const uint S = 0;
layout(constant_id = kSpecPairs) const uint P = 0;
layout(constant_id = kSpecEntries) const uint ENTRIES = 1;  // E
layout(constant_id = kSpecBones) const uint NB = 0;         // bone coefficients: skull, then jaw modes
// Invocations per workgroup (specialization constant kSpecLanes): kGpuLanes on a GPU
// (kGpuPcgLanes for the PCG); on a CPU device (lavapipe) the subgroup size, 8; K for
// precondition and update. lavapipe runs a workgroup's invocations on one thread in SIMD
// lanes and executes every branch of divergent control flow (masked); inside any loop or
// branch each loaded component costs a per-lane loop, and a subgroup reduction a loop over the
// lanes. So the kernels hoist what is uniform (a patch's parameters) to the top level, keep
// branch bodies small or branch-free, and reduce once per workgroup, not per item.
layout(local_size_x_id = kSpecLanes) in;
const uint LANES = gl_WorkGroupSize.x;
layout(constant_id = kSpecSubgroup) const uint SUBGROUP = 4;  // the device's subgroup size (a lower bound)
const uint MAXM = kMaxModes;                                  // the most modes a model may have here
const uint N = 6u + M;
const uint NN = N * N;
const uint KN = K * N;
const uint NP = (N + 3u) / 4u * 4u;  // row stride of H's blocks and Minv, per-patch stride of the CG vectors
const uint BS = N * NP;              // floats per block
const uint KNP = K * NP;
const uint PS = 12u + M;      // floats per patch parameters: R (row-major), t, alpha
const uint SD = 1u + 7u * M;  // floats per sample: thickness, d_thickness (M), d_point (3M), d_normal (3M)
const uint VERTEX_GROUPS = (V + kVertexGroup - 1u) / kVertexGroup;  // workgroups of vertex.comp, blend, normals

// The bones buffer (docs/design.md#bone-inference; DeviceLayout::bone_floats() on the host),
// in floats unless named ...4 (vec4s). What the host writes per solve: a header (active,
// prior, k0, 0), c0, the released anchors' quadratic g_a (NB) and H_a (NB x NB, row-major),
// then per device sample j and coefficient i the vec4s Pb_j[:, i] and Pn_j[:, i] (w 0).
const uint BI_PRIOR = 1u, BI_K0 = 2u, BI_C0 = 4u, BI_GA = 4u + NB, BI_HA = 4u + 2u * NB;
const uint BI_JAC4 = (4u + 2u * NB + NB * NB + 3u) / 4u;
// What the kernels write: the border B (K N x NB, row (k, l) at (k N + l) NBP, the padding
// zero), W = D^-1 B (the same shape), the corner H_c (NB x NB, undamped), the Schur part B^T W
// (NB x NB), g_c (NB), then per sample its rows scaled by sqrt(w): Q (N vec4s), J_c (NB), r (1).
// B's and W's rows are NBP = NB rounded up to 4 floats apart, so that the PCG reads them as
// vec4s: a scalar texel fetch is a call on llvmpipe, and the joint PCG's time was in them.
const uint NBP = (NB + 3u) / 4u * 4u;
const uint BW_BORDER = 4u * (BI_JAC4 + 2u * S * NB), BW_W = BW_BORDER + KN * NBP, BW_HC = BW_W + KN * NBP;
const uint BW_SCHUR = BW_HC + NB * NB, BW_GC = BW_SCHUR + NB * NB;
const uint BW_ROWS4 = (BW_GC + NB + 3u) / 4u, ROW4 = N + NB + 1u;
// The PCG's step in the bones (NB floats: their rows of x) after its six vectors in Cg, then
// their rows of r and p while a call is open between dispatches (pcg.comp).
const uint CG_BONES = 6u * KNP;
const uint CG_BONES_OPEN = CG_BONES + NB;

// The settings block (sp) and the state block (st) are declared in shader_interface.h.
layout(std430, binding = kBindingPatchInfo) readonly buffer PatchInfo { uvec4 patch_info[]; };  // entry offset, count, sample offset, count
layout(binding = kTexelEntryMean) uniform samplerBuffer entry_mean_t;    // U (xyz), blend weight (w)
layout(binding = kTexelEntryModes) uniform samplerBuffer entry_modes_t;  // [e * M + m]: D column m (xyz)
layout(binding = kTexelEntryInfo) uniform usamplerBuffer entry_info_t;   // vertex, patch
layout(binding = kTexelOwnerOffset) uniform usamplerBuffer owner_offset_t;  // V + 1
layout(binding = kTexelOwnerEntry) uniform usamplerBuffer owner_entry_t;    // entries per vertex
layout(binding = kTexelPairInfo) uniform usamplerBuffer pair_info_t;      // a < b, shared offset, count
layout(binding = kTexelPairShared) uniform usamplerBuffer pair_shared_t;    // (entry in a, entry in b)
layout(binding = kTexelBlockRow) uniform usamplerBuffer block_row_t;        // K + 1
layout(binding = kTexelBlockCol) uniform usamplerBuffer block_col_t;        // (column patch, block index)
layout(binding = kTexelSampleInfo) uniform usamplerBuffer sample_info_t;    // entry, patch
layout(binding = kTexelSampleData) uniform samplerBuffer sample_data_t;     // S * SD
layout(binding = kTexelSampleTarget) uniform samplerBuffer sample_target_t; // [2j] bone point (w: E_A factor), [2j+1] bone normal
layout(std430, binding = kBindingInvVariance) readonly buffer InvVariance { float inv_variance[]; };  // K * M
layout(std430, binding = kBindingParams) buffer Params { float params[]; };  // 2 slots * K * PS, then 2 slots * NB
// H: (K + 2P) blocks, N x N, rows NP apart (0..K-1 diagonal, K + 2p and K + 2p + 1 pair p's),
// then K spare ones (assemble_pairs.comp); written and read as vec4 rows: the assembly writes
// them and the PCG's product reads them through the storage view (llvmpipe inlines an image
// load, where a texel fetch is a call to a sampling function), the rest through the texel view.
layout(rgba32f, binding = kImageBlocks) uniform imageBuffer blocks_rw;
layout(binding = kTexelBlocks) uniform samplerBuffer blocks4;
layout(std430, binding = kBindingGradient) buffer Gradient { float gradient[]; };  // K * N: J^T r
layout(std430, binding = kBindingCg) coherent buffer Cg { float cg[]; };   // x, r, z, p, q, damping: 6 * K * NP; the bones' step: NB
layout(std430, binding = kBindingMinv) buffer Minv { float minv[]; };        // K blocks (as H's): inverse damped diagonal
layout(std430, binding = kBindingPartials) buffer Partials { float partials[]; };
layout(std430, binding = kBindingConstraints) readonly buffer Constraints { Constraint constraints[]; };
struct FaceVertex {
  vec4 position;
  vec4 normal;
};
layout(std430, binding = kBindingFace) buffer Face { FaceVertex face[]; };   // the blended face, bound as a vertex buffer
layout(std430, binding = kBindingTriangles) readonly buffer Triangles { uvec4 triangles[]; };
layout(std430, binding = kBindingVertexTriOffset) readonly buffer VertexTriOffset { uint vertex_tri_offset[]; };  // V + 1
layout(std430, binding = kBindingVertexTri) readonly buffer VertexTri { uint vertex_tri[]; };
// Per solve: the constraint terms of each patch, [0, K] offsets then (local entry, constraint) pairs.
layout(std430, binding = kBindingTerms) readonly buffer Terms { uint terms[]; };
layout(r32f, binding = kImageXs) writeonly uniform imageBuffer xs_out;    // 2 slots * E * 3: predictions
layout(binding = kTexelXs) uniform samplerBuffer xs_t;                    // the same, read
layout(std430, binding = kBindingVertexMean) buffer VertexMean { vec4 vertex_mean[]; };  // 2 slots * V: owners' mean, count
layout(binding = kTexelVertexMean) uniform samplerBuffer vertex_mean_t;   // the same, read
layout(binding = kTexelMoments) uniform samplerBuffer moments_t;         // (K + P) x MS: device_layout.h
layout(binding = kTexelParams) uniform samplerBuffer params_t;           // params, read (by all but update)
layout(std430, binding = kBindingBones) buffer Bones { float bones[]; };  // the layout above
layout(binding = kTexelBones) uniform samplerBuffer bones_t;             // the same, read
layout(binding = kTexelBones4) uniform samplerBuffer bones4_t;           // the same, read as vec4s
layout(binding = kTexelVertexTriOffset) uniform usamplerBuffer vertex_tri_offset_t;  // V + 1
layout(binding = kTexelVertexTri) uniform usamplerBuffer vertex_tri_t;
layout(binding = kTexelTriangles) uniform usamplerBuffer triangles_t;
layout(binding = kTexelFace) uniform samplerBuffer face_t;  // the face as vec4s: [2v] position, [2v + 1] normal

// Reads through the texel views (shader_interface.h: gathers on lavapipe).
vec4 entry_mean(uint e) { return texelFetch(entry_mean_t, int(e)); }
uvec2 entry_info(uint e) { return texelFetch(entry_info_t, int(e)).xy; }
uint owner_offset(uint v) { return texelFetch(owner_offset_t, int(v)).x; }
uint owner_entry(uint o) { return texelFetch(owner_entry_t, int(o)).x; }
uvec4 pair_info(uint p) { return texelFetch(pair_info_t, int(p)); }
uvec2 pair_shared(uint i) { return texelFetch(pair_shared_t, int(i)).xy; }
uint block_row(uint k) { return texelFetch(block_row_t, int(k)).x; }
uvec2 block_col(uint b) { return texelFetch(block_col_t, int(b)).xy; }
uvec4 sample_info(uint j) { return texelFetch(sample_info_t, int(j)); }
float sample_data(uint i) { return texelFetch(sample_data_t, int(i)).x; }
vec4 sample_target(uint i) { return texelFetch(sample_target_t, int(i)); }
vec4 vertex_mean_of(uint i) { return texelFetch(vertex_mean_t, int(i)); }

uint param_base(uint slot, uint k) { return (slot * K + k) * PS; }
// After both slots of patch parameters, both slots of the NB bone coefficients.
uint bone_param(uint slot, uint i) { return 2u * K * PS + slot * NB + i; }

float bone_float(uint i) { return texelFetch(bones_t, int(i)).x; }
// Whether this solve has the bones as unknowns (the header's first float).
bool bones_active() { return NB > 0u && bone_float(0u) != 0.0; }
// The bones' coefficients of this solve: NB with the bones as unknowns, else 0. The kernels
// that run either way take the bones' work in loops up to it rather than under an if: lavapipe
// runs an if's body masked whatever its condition, a loop only while some lane is in it.
uint bone_count() { return bones_active() ? NB : 0u; }
// c_i - c0_i at the parameters of `slot`.
float bone_delta(uint slot, uint i) { return texelFetch(params_t, int(bone_param(slot, i))).x - bone_float(BI_C0 + i); }
// Sample j's bone point and direction Jacobians, column i (d b_j / d c_i, d n_j / d c_i).
vec3 bone_dpoint(uint j, uint i) { return texelFetch(bones4_t, int(BI_JAC4 + 2u * (j * NB + i))).xyz; }
vec3 bone_dnormal(uint j, uint i) { return texelFetch(bones4_t, int(BI_JAC4 + 2u * (j * NB + i) + 1u)).xyz; }

// One patch's parameters in registers, through the parameters' texel view (written by update
// in an earlier dispatch): a gather, also where the invocations load different patches, as in
// assemble_pairs (a storage-buffer load would be a loop over the lanes there).
struct PatchState {
  mat3 R;
  vec3 t;
  float alpha[MAXM];
};

PatchState load_patch(uint slot, uint k) {
  const int pb = int(param_base(slot, k));
  PatchState s;
  [[unroll]] for (uint r = 0; r < 3u; ++r)
    [[unroll]] for (uint c = 0; c < 3u; ++c) s.R[c][r] = texelFetch(params_t, pb + int(3u * r + c)).x;
  s.t = vec3(texelFetch(params_t, pb + 9).x, texelFetch(params_t, pb + 10).x, texelFetch(params_t, pb + 11).x);
  [[unroll]] for (uint m = 0; m < MAXM; ++m) s.alpha[m] = m < M ? texelFetch(params_t, pb + 12 + int(m)).x : 0.0;
  return s;
}

vec3 entry_mode(uint e, uint m) { return texelFetch(entry_modes_t, int(e * M + m)).xyz; }

// u = U + D alpha of entry e.
vec3 shape_of(uint e, PatchState s) {
  vec3 u = entry_mean(e).xyz;
  for (uint m = 0; m < M; ++m) u += s.alpha[m] * entry_mode(e, m);
  return u;
}

vec3 load_x(uint slot, uint e) {
  const uint b = (slot * ENTRIES + e) * 3u;
  return vec3(texelFetch(xs_t, int(b)).x, texelFetch(xs_t, int(b + 1u)).x, texelFetch(xs_t, int(b + 2u)).x);
}

float sample_thickness(uint j) { return sample_data(j * SD); }
float sample_dthickness(uint j, uint m) { return sample_data(j * SD + 1u + m); }
vec3 sample_dpoint(uint j, uint m) {
  uint b = j * SD + 1u + M + 3u * m;
  return vec3(sample_data(b), sample_data(b + 1u), sample_data(b + 2u));
}
vec3 sample_dnormal(uint j, uint m) {
  uint b = j * SD + 1u + 4u * M + 3u * m;
  return vec3(sample_data(b), sample_data(b + 1u), sample_data(b + 2u));
}

float sample_weight(uint j) { return sample_target(2u * j).w; }  // the factor on its E_A weight

// E_A residual direction for sample j (unweighted): r = x - b - B alpha - d (n + N alpha),
// d = thickness + d_thickness . alpha; also d and n + N alpha for the Jacobian. With the bones
// as unknowns, b and n move with the coefficients of `slot`: b + Pb (c - c0), n + Pn (c - c0).
vec3 anatomy_residual(uint j, uint slot, PatchState s, vec3 x, out float d, out vec3 nn) {
  vec3 b = sample_target(2u * j).xyz;
  nn = sample_target(2u * j + 1u).xyz;
  const uint nb = bone_count();
  for (uint i = 0; i < nb; ++i) {
    const float dc = bone_delta(slot, i);
    b += dc * bone_dpoint(j, i);
    nn += dc * bone_dnormal(j, i);
  }
  d = sample_thickness(j);
  for (uint m = 0; m < M; ++m) {
    const float a = s.alpha[m];
    b += a * sample_dpoint(j, m);
    nn += a * sample_dnormal(j, m);
    d += a * sample_dthickness(j, m);
  }
  return x - b - d * nn;
}

// Perspective projection of x to normalized device coordinates, and d proj / d x (2 x 3, rows).
// A = the view-projection (A[c][r]: column c, row r), loaded once at the top level.
vec2 project(mat4 A, vec3 x, out vec3 row0, out vec3 row1) {
  const vec4 h = A * vec4(x, 1.0);
  vec2 q = h.xy / h.w;
  row0 = (vec3(A[0][0], A[1][0], A[2][0]) - q.x * vec3(A[0][3], A[1][3], A[2][3])) / h.w;
  row1 = (vec3(A[0][1], A[1][1], A[2][1]) - q.y * vec3(A[0][3], A[1][3], A[2][3])) / h.w;
  return q;
}

// A slot per subgroup: at most one per invocation, whatever size the device's subgroups are.
shared float red_sum[LANES];

// The sum of v over the workgroup, returned to every invocation. Call in uniform control flow.
float workgroup_sum(float v) {
  if (LANES == 1u) return v;
  const float s = subgroupAdd(v);
  barrier();  // the previous call's readers are done with red_sum
  if (subgroupElect()) red_sum[gl_SubgroupID] = s;
  memoryBarrierShared();
  barrier();
  float t = 0.0;
  for (uint g = 0; g < gl_NumSubgroups; ++g) t += red_sum[g];
  return t;
}
