#include "solver_kernels.h"

#include <algorithm>
#include <string>
#include <vector>

#include "shader_interface.h"

namespace facesculpt {
namespace {

// SPIR-V words, compiled from compute/*.comp at build time (glslc -mfmt=num).
const std::vector<uint32_t> kPredictSpv = {
#include "predict.comp.inc"
};
const std::vector<uint32_t> kVertexSpv = {
#include "vertex.comp.inc"
};
const std::vector<uint32_t> kAcceptSpv = {
#include "accept.comp.inc"
};
const std::vector<uint32_t> kDiagSpv = {
#include "assemble_diag.comp.inc"
};
const std::vector<uint32_t> kPairsSpv = {
#include "assemble_pairs.comp.inc"
};
const std::vector<uint32_t> kPcgSpv = {
#include "pcg.comp.inc"
};
const std::vector<uint32_t> kPreconditionSpv = {
#include "precondition.comp.inc"
};
const std::vector<uint32_t> kUpdateSpv = {
#include "update.comp.inc"
};
const std::vector<uint32_t> kBlendSpv = {
#include "blend.comp.inc"
};
const std::vector<uint32_t> kNormalsSpv = {
#include "normals.comp.inc"
};
const std::vector<uint32_t> kBoneRowsSpv = {
#include "bone_rows.comp.inc"
};
const std::vector<uint32_t> kBoneBorderSpv = {
#include "assemble_bones.comp.inc"
};
const std::vector<uint32_t> kBoneSchurSpv = {
#include "bone_schur.comp.inc"
};
const std::vector<uint32_t> kBoneCornerSpv = {
#include "bone_corner.comp.inc"
};

const char* const kNames[kKernelCount] = {
    "begin",      "predict",     "vertex",   "initial", "assemble_diag", "assemble_pairs", "precondition",
    "pcg",        "update",      "accept",   "blend",   "normals",       "bone_rows",      "assemble_bones",
    "bone_schur", "bone_corner", "pcg_bones"};
const std::vector<uint32_t>* const kSpv[kKernelCount] = {
    &kAcceptSpv,       &kPredictSpv,    &kVertexSpv,    &kAcceptSpv,     &kDiagSpv,  &kPairsSpv,
    &kPreconditionSpv, &kPcgSpv,        &kUpdateSpv,    &kAcceptSpv,     &kBlendSpv, &kNormalsSpv,
    &kBoneRowsSpv,     &kBoneBorderSpv, &kBoneSchurSpv, &kBoneCornerSpv, &kPcgSpv};

uint32_t subgroup_size(const VulkanDispatch& vk, VkPhysicalDevice device) {
  VkPhysicalDeviceSubgroupProperties sg{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  p2.pNext = &sg;
  vk.GetPhysicalDeviceProperties2(device, &p2);
  return sg.subgroupSize;
}

}  // namespace

const char* kernel_name(Kernel kernel) { return kNames[kernel]; }

const std::vector<TexelView>& texel_views() {
  using namespace gpu;
  static const std::vector<TexelView> views = {
      {kTexelBlocks, kBindingBlocks, VK_FORMAT_R32G32B32A32_SFLOAT, false},
      {kTexelMinv, kBindingMinv, VK_FORMAT_R32G32B32A32_SFLOAT, false},
      {kImageCg, kBindingCg, VK_FORMAT_R32_SFLOAT, true},
      {kTexelEntryMean, kBindingEntryMean, VK_FORMAT_R32G32B32A32_SFLOAT, false},
      {kTexelEntryModes, kBindingEntryModes, VK_FORMAT_R32G32B32A32_SFLOAT, false},
      {kTexelEntryInfo, kBindingEntryInfo, VK_FORMAT_R32G32_UINT, false},
      {kTexelOwnerOffset, kBindingOwnerOffset, VK_FORMAT_R32_UINT, false},
      {kTexelOwnerEntry, kBindingOwnerEntry, VK_FORMAT_R32_UINT, false},
      {kTexelPairShared, kBindingPairShared, VK_FORMAT_R32G32_UINT, false},
      {kTexelBlockRow, kBindingBlockRow, VK_FORMAT_R32_UINT, false},
      {kTexelBlockCol, kBindingBlockCol, VK_FORMAT_R32G32_UINT, false},
      {kTexelSampleInfo, kBindingSampleInfo, VK_FORMAT_R32G32B32A32_UINT, false},
      {kTexelSampleData, kBindingSampleData, VK_FORMAT_R32_SFLOAT, false},
      {kTexelSampleTarget, kBindingSampleTarget, VK_FORMAT_R32G32B32A32_SFLOAT, false},
      {kTexelXs, kBindingXs, VK_FORMAT_R32_SFLOAT, false},
      {kImageXs, kBindingXs, VK_FORMAT_R32_SFLOAT, true},
      {kTexelVertexMean, kBindingVertexMean, VK_FORMAT_R32G32B32A32_SFLOAT, false},
      {kTexelMoments, kBindingMoments, VK_FORMAT_R32G32B32A32_SFLOAT, false},
      {kImageCg4, kBindingCg, VK_FORMAT_R32G32B32A32_SFLOAT, true},
      {kTexelParams, kBindingParams, VK_FORMAT_R32_SFLOAT, false},
      {kImageBlocks, kBindingBlocks, VK_FORMAT_R32G32B32A32_SFLOAT, true},
      {kTexelPairInfo, kBindingPairInfo, VK_FORMAT_R32G32B32A32_UINT, false},
      {kTexelBones, kBindingBones, VK_FORMAT_R32_SFLOAT, false},
      {kTexelBones4, kBindingBones, VK_FORMAT_R32G32B32A32_SFLOAT, false},
      {kTexelVertexTriOffset, kBindingVertexTriOffset, VK_FORMAT_R32_UINT, false},
      {kTexelVertexTri, kBindingVertexTri, VK_FORMAT_R32_UINT, false},
      {kTexelTriangles, kBindingTriangles, VK_FORMAT_R32G32B32A32_UINT, false},
      {kTexelFace, kBindingFace, VK_FORMAT_R32G32B32A32_SFLOAT, false},
  };
  return views;
}

Result<SolverKernels> create_solver_kernels(VulkanContext* context, const DeviceLayout& L, int lanes_option) {
  SolverKernels out;
  std::vector<VkDescriptorType> types(gpu::kBindingCount, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER);
  for (const TexelView& v : texel_views()) {
    if (v.binding != types.size()) return fail("vulkan solver: the texel views are not numbered in order");
    types.push_back(v.storage ? VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER : VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER);
  }
  if (types.size() != gpu::kDescriptorCount) return fail("vulkan solver: a texel view is missing");
  auto set = KernelSet::create(&context->vk(), context->device(), types, 16);
  if (!set) return set;
  out.set = std::move(*set);
  const uint32_t subgroup = subgroup_size(context->vk(), context->physical_device());
  const VkPhysicalDeviceLimits& lim = context->properties().limits;
  const uint32_t max_group = std::min(lim.maxComputeWorkGroupSize[0], lim.maxComputeWorkGroupInvocations);
  if (L.K > max_group)  // update runs one workgroup of K invocations
    return fail("vulkan solver: " + std::to_string(L.K) + " patches; this device allows at most " +
                std::to_string(max_group));
  // On a CPU device a workgroup of one subgroup (compute/README.md: shaped for lavapipe). A
  // lanes option the device cannot run is refused, naming its limit; the device's own choice
  // is capped at that limit.
  const bool cpu_device = context->properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
  if (lanes_option < 0 || uint32_t(lanes_option) > max_group)
    return fail("vulkan solver: lanes " + std::to_string(lanes_option) + " outside 1 to " + std::to_string(max_group) +
                " (this device's maxComputeWorkGroupSize / maxComputeWorkGroupInvocations; 0: the device's choice)");
  auto lanes_or = [&](uint32_t gpu_lanes) {
    return std::min(max_group, lanes_option > 0 ? uint32_t(lanes_option) : cpu_device ? subgroup : gpu_lanes);
  };
  const uint32_t lanes = lanes_or(gpu::kGpuLanes), pcg_lanes = lanes_or(gpu::kGpuPcgLanes);
  // The kernels' shared memory (common.glsl's reduction, a slot per invocation; assembly's
  // block; pcg's bone vectors and corner triangles) within the device's.
  const uint32_t tri = gpu::kMaxBones * (gpu::kMaxBones + 1) / 2, acc = L.N * L.N + L.N;
  const uint32_t shared_bytes = 4 * std::max({pcg_lanes + 6 * gpu::kMaxBones + 3 * tri + 1, lanes + acc, L.K + acc});
  if (shared_bytes > lim.maxComputeSharedMemorySize)
    return fail("vulkan solver: the kernels need " + std::to_string(shared_bytes) + " bytes of shared memory; this " +
                "device has " + std::to_string(lim.maxComputeSharedMemorySize) + " (maxComputeSharedMemorySize)");
  out.lanes = lanes;
  for (int k = 0; k < kKernelCount; ++k) {
    if (k == kInitial || k == kAccept) {  // the pipeline of begin, in another push mode
      out.index[k] = out.index[kBegin];
      continue;
    }
    // update: one invocation per patch, in one workgroup; precondition one per patch in
    // workgroups of `lanes`, so that a CPU device spreads its Cholesky factorizations over
    // its cores.
    const uint32_t l = k == kPcg || k == kPcgBones ? pcg_lanes : k == kUpdate ? L.K : lanes;
    std::vector<uint32_t> spec(gpu::kSpecCount);
    spec[gpu::kSpecModes] = L.M;
    spec[gpu::kSpecPatches] = L.K;
    spec[gpu::kSpecVertices] = L.V;
    spec[gpu::kSpecSamples] = L.S;
    spec[gpu::kSpecPairs] = L.P;
    spec[gpu::kSpecLanes] = l;
    spec[gpu::kSpecSubgroup] = subgroup;
    spec[gpu::kSpecEntries] = L.E;
    spec[gpu::kSpecBones] = L.NB;
    spec[gpu::kSpecBonesOn] = k == kPcgBones ? 1 : 0;
    auto index = out.set->add(kNames[k], *kSpv[k], spec);
    if (!index) return index;
    out.index[k] = *index;
  }
  return out;
}

}  // namespace facesculpt
