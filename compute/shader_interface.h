// The contract between the host and the kernels, read by both languages: C++ includes it
// (names in facesculpt::gpu), GLSL through common.glsl (glslc's #include, resolved next to
// the including file). Binding numbers, specialization constant ids, push-constant values,
// size limits, and the std430 layout of the blocks the host writes or reads directly. Change
// a number here and both sides follow; the static_asserts pin the C++ mirror to std430.
// See docs/design.md#vulkan.
#ifndef FACESCULPT_COMPUTE_SHADER_INTERFACE_H
#define FACESCULPT_COMPUTE_SHADER_INTERFACE_H

#ifdef __cplusplus
#include <cstddef>
#include <cstdint>
namespace facesculpt::gpu {
using uint = std::uint32_t;
struct mat4 {
  float m[16];  // column-major, as GLSL's
};
#define FS_CONST(name, value) inline constexpr uint name = value
#else
#define FS_CONST(name, value) const uint name = value
#endif

// The most modes a model may have: the kernels keep a patch's alpha in registers (MAXM).
FS_CONST(kMaxModes, 10u);
// The most bone coefficients (skull + jaw modes) the kernels take as unknowns: the PCG keeps
// the bones' damped corner and its factor in shared memory (2 x 820 floats at 40).
FS_CONST(kMaxBones, 40u);
// A constraint record's vertex_kind: the vertex, with this bit set for a projection target.
FS_CONST(kProjectionBit, 0x80000000u);
// ... and with this bit too for one of the vertex's mirror image (ProjectionTarget::mirrored).
FS_CONST(kMirrorBit, 0x40000000u);
FS_CONST(kVertexMask, 0x3fffffffu);
// Vertices per workgroup of vertex.comp, blend.comp and normals.comp (and energy partials).
FS_CONST(kVertexGroup, 64u);
// Invocations per workgroup on a GPU (specialization constant kSpecLanes); the PCG's one
// workgroup is wider. A CPU device (lavapipe) uses its subgroup size instead: compute/README.md.
FS_CONST(kGpuLanes, 64u);
FS_CONST(kGpuPcgLanes, 256u);

// Specialization constant ids: the model's sizes and the workgroup shape.
FS_CONST(kSpecModes, 0u);     // M
FS_CONST(kSpecPatches, 1u);   // K
FS_CONST(kSpecVertices, 2u);  // V
FS_CONST(kSpecSamples, 3u);   // S
FS_CONST(kSpecPairs, 4u);     // P
FS_CONST(kSpecLanes, 5u);     // local_size_x
FS_CONST(kSpecSubgroup, 6u);  // the device's subgroup size
FS_CONST(kSpecEntries, 7u);   // E
FS_CONST(kSpecBones, 8u);     // NB: the model's bone coefficients (skull + jaw modes)
FS_CONST(kSpecBonesOn, 9u);   // pcg: 1 for its pipeline with the bones as unknowns
FS_CONST(kSpecCount, 10u);

// pcg's push value: a mode in the low 2 bits, the most CG iterations the dispatch may run
// above them (kPcgSliceShift; 0: no limit). kPcgStart starts a call, kPcgResume resumes the one
// left open, kPcgCalibrate runs iterations until max_pcg whatever the residual, so that the
// host learns where llvmpipe's loop budget ends the loop (SolverKernels::pcg_slice).
FS_CONST(kPcgStart, 0u);
FS_CONST(kPcgResume, 1u);
FS_CONST(kPcgCalibrate, 2u);
FS_CONST(kPcgModeMask, 3u);
FS_CONST(kPcgSliceShift, 2u);

// Push constant of predict.comp and vertex.comp: which parameter slot they read.
FS_CONST(kSlotCurrent, 0u);
FS_CONST(kSlotTrial, 1u);
// Push constant of accept.comp: reset the solve, sum the initial energy, or judge a step.
FS_CONST(kAcceptBegin, 0u);
FS_CONST(kAcceptInitial, 1u);
FS_CONST(kAcceptStep, 2u);

// A small decrease ends a solve only for a step taken at mu <= this (LevenbergOptions::kConvergedMu).
#ifdef __cplusplus
inline constexpr float kConvergedMu = 1e-2f;
#else
const float kConvergedMu = 1e-2;
#endif

// Storage buffer bindings (one descriptor set; binding i is the same buffer in every kernel).
FS_CONST(kBindingSettings, 0u);
FS_CONST(kBindingState, 1u);
FS_CONST(kBindingPatchInfo, 2u);
FS_CONST(kBindingEntryMean, 3u);
FS_CONST(kBindingEntryModes, 4u);
FS_CONST(kBindingEntryInfo, 5u);
FS_CONST(kBindingOwnerOffset, 6u);
FS_CONST(kBindingOwnerEntry, 7u);
FS_CONST(kBindingPairInfo, 8u);
FS_CONST(kBindingPairShared, 9u);
FS_CONST(kBindingBlockRow, 10u);
FS_CONST(kBindingBlockCol, 11u);
FS_CONST(kBindingSampleInfo, 12u);
FS_CONST(kBindingSampleData, 13u);
FS_CONST(kBindingSampleTarget, 14u);
FS_CONST(kBindingInvVariance, 15u);
FS_CONST(kBindingParams, 16u);
FS_CONST(kBindingBlocks, 17u);
FS_CONST(kBindingGradient, 18u);
FS_CONST(kBindingCg, 19u);
FS_CONST(kBindingMinv, 20u);
FS_CONST(kBindingPartials, 21u);
FS_CONST(kBindingConstraints, 22u);
FS_CONST(kBindingFace, 23u);
FS_CONST(kBindingTriangles, 24u);
FS_CONST(kBindingVertexTriOffset, 25u);
FS_CONST(kBindingVertexTri, 26u);
FS_CONST(kBindingTerms, 27u);
FS_CONST(kBindingXs, 28u);
FS_CONST(kBindingVertexMean, 29u);
FS_CONST(kBindingMoments, 30u);
// The bones as unknowns (docs/design.md#bone-inference): what the host writes per solve (the
// coefficients' start, prior and released anchors, the samples' Jacobians), then what the
// kernels assemble (border, W, corner, the samples' rows). One buffer: lavapipe allows 32
// storage buffers per stage.
FS_CONST(kBindingBones, 31u);
FS_CONST(kBindingCount, 32u);

// Texel-buffer views of some of those buffers, bound after them: the same memory, read through
// the texture path. On lavapipe a storage-buffer load inside a loop or branch is a loop over
// the SIMD lanes with a branch per lane and component, a texel fetch one gather
// (docs/performance.md has what each change bought). A kernel reads through a
// uniform view only what no invocation of its own dispatch writes; the PCG reads and writes its
// vectors through the storage view and nothing else.
FS_CONST(kTexelBlocks, 32u);           // uniform, RGBA32F: blocks (H)
FS_CONST(kTexelMinv, 33u);             // uniform, RGBA32F: minv
FS_CONST(kImageCg, 34u);               // storage, R32F: cg
FS_CONST(kTexelEntryMean, 35u);        // uniform, RGBA32F
FS_CONST(kTexelEntryModes, 36u);       // uniform, RGBA32F
FS_CONST(kTexelEntryInfo, 37u);        // uniform, RG32UI
FS_CONST(kTexelOwnerOffset, 38u);      // uniform, R32UI
FS_CONST(kTexelOwnerEntry, 39u);       // uniform, R32UI
FS_CONST(kTexelPairShared, 40u);       // uniform, RG32UI
FS_CONST(kTexelBlockRow, 41u);         // uniform, R32UI
FS_CONST(kTexelBlockCol, 42u);         // uniform, RG32UI
FS_CONST(kTexelSampleInfo, 43u);       // uniform, RGBA32UI
FS_CONST(kTexelSampleData, 44u);       // uniform, R32F
FS_CONST(kTexelSampleTarget, 45u);     // uniform, RGBA32F
FS_CONST(kTexelXs, 46u);               // uniform, R32F: xs, read (by all but predict)
FS_CONST(kImageXs, 47u);               // storage, R32F: xs, written (by predict)
FS_CONST(kTexelVertexMean, 48u);       // uniform, RGBA32F: vertex_mean, read (by all but vertex)
FS_CONST(kTexelMoments, 49u);          // uniform, RGBA32F: the overlap moments
FS_CONST(kImageCg4, 50u);              // storage, RGBA32F: cg, read as vec4s (by the PCG)
FS_CONST(kTexelParams, 51u);           // uniform, R32F: params, read (by assemble_pairs)
FS_CONST(kImageBlocks, 52u);           // storage, RGBA32F: blocks, written (by the assembly) and read by the PCG
FS_CONST(kTexelPairInfo, 53u);         // uniform, RGBA32UI
FS_CONST(kTexelBones, 54u);            // uniform, R32F: bones, read
FS_CONST(kTexelBones4, 55u);           // uniform, RGBA32F: bones, read as vec4s
FS_CONST(kTexelVertexTriOffset, 56u);  // uniform, R32UI (by normals)
FS_CONST(kTexelVertexTri, 57u);        // uniform, R32UI (by normals)
FS_CONST(kTexelTriangles, 58u);        // uniform, RGBA32UI (by normals)
FS_CONST(kTexelFace, 59u);             // uniform, RGBA32F: face, read (its positions, by normals)
FS_CONST(kDescriptorCount, 60u);

// What the host writes per solve (128 bytes): the energy weights, the stopping rules and the
// Levenberg schedule (docs/design.md#levenberg): mu starts at lm_initial_mu; an accepted step
// sets mu = max(mu / lm_decrease, lm_min_mu), a rejected one mu *= lm_increase, and
// lm_max_rejections rejections in a row end the solve.
#ifdef __cplusplus
struct SolveSettings {
#else
layout(std430, binding = kBindingSettings) readonly buffer SolveSettings {
#endif
  mat4 view_projection;
  float w_projection, w_position, w_overlap, w_anatomy;
  float w_tikhonov, rel_tol, abs_tol, pcg_tol;
  uint num_constraints, max_gn, max_pcg, lm_max_rejections;
  float lm_initial_mu, lm_decrease, lm_increase, lm_min_mu;
#ifdef __cplusplus
};
static_assert(sizeof(SolveSettings) == 128 && offsetof(SolveSettings, lm_initial_mu) == 112);
#else
}
sp;
#endif

// How the PCG calls of a solve ended, besides converging or reaching max_pcg (State::pcg_stop,
// or-ed over the solve's calls): a direction of non-positive or non-finite curvature (p.q <= 0,
// the system not positive definite), or a loop the driver ended before either (llvmpipe's loop
// budget, docs/design.md#pcg-stop).
FS_CONST(kPcgBreakdown, 1u);
FS_CONST(kPcgCutShort, 2u);

// The solve's state, decided on the device; the host reads the first 32 bytes back (the
// report) and the done flag between command buffers.
#ifdef __cplusplus
struct State {
#else
layout(std430, binding = kBindingState) coherent buffer State {
#endif
  float e_initial, e_current;
  uint gn_iterations, pcg_iterations;  // pcg_iterations: summed over the solve's PCG calls
  float pcg_residual;                  // the last PCG call's relative residual |r| / |r0|
  uint steps, pcg_stop, cur;           // pcg_stop: kPcgBreakdown | kPcgCutShort; cur: which
                                       // parameter slot (0/1) holds the current solution
  uint done, accepted;
  float mu;
  uint attempts, need_assembly;
  float e_trial;
  // The last PCG's step dx as the Gauss-Newton model prices it: -g.dx, at most the model's
  // decrease of E and nearly all of it at small mu (pcg.comp, read by accept.comp).
  float model_decrease;
  uint pad1;
  // Indirect dispatch arguments (x, y, z, unused) of the next step's kernels.
  uint dispatch_diag[4], dispatch_pairs[4], dispatch_patches[4], dispatch_vertices[4], dispatch_one[4];
  uint dispatch_final[4];         // the blend: once done
  uint dispatch_patch_groups[4];  // precondition: one invocation per patch, workgroups of its lanes
  // The bones' kernels, 0 unless the bones are unknowns: per sample, per patch (assembly),
  // per patch (every step), per bone coefficient (every step).
  uint dispatch_bone_rows[4], dispatch_bone_border[4], dispatch_bone_schur[4], dispatch_bone_corner[4];
  // A PCG call that runs over more than one dispatch (a slice of iterations each, pcg's push
  // value): open between them, with its scalars (its b.x is model_decrease); pcg_resumes counts
  // the dispatches that resumed one.
  uint pcg_open, pcg_call_iterations, pcg_resumes;
  float pcg_rz, pcg_rr, pcg_rr0, pcg_pad0, pcg_pad1;
  uint dispatch_pcg_resume[4];  // the resuming pcg dispatch: one workgroup while a call is open, else none
#ifdef __cplusplus
};
static_assert(sizeof(State) == 288 && offsetof(State, dispatch_diag) == 64 && offsetof(State, dispatch_final) == 144);
#else
}
st;
#endif

// One position or projection constraint (20 bytes, the array stride in std430).
struct Constraint {
  float tx, ty, tz, weight;  // target (projection: ndc xy) and the constraint's own weight
  uint vertex_kind;          // vertex | kProjectionBit for a projection target (| kMirrorBit)
};

#undef FS_CONST
#ifdef __cplusplus
static_assert(sizeof(Constraint) == 20);
}  // namespace facesculpt::gpu
#endif
#endif  // FACESCULPT_COMPUTE_SHADER_INTERFACE_H
