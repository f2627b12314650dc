// The solver's compute pipelines (docs/design.md#vulkan): one per kernel of compute/*.comp,
// specialized for the model's sizes and the device's workgroup shape, all on one descriptor
// set (binding i = buffer i, gpu::kBinding*, then the texel-buffer views, gpu::kTexel* and
// gpu::kImage*) and a 4-byte push constant.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include "device_layout.h"
#include "shader_interface.h"
#include "vulkan/kernel_set.h"
#include "vulkan/vulkan_context.h"

namespace facesculpt {

// The solver's dispatches. begin, initial and accept are accept.comp in its three push modes.
// bone_rows, assemble_bones, bone_schur, bone_corner and pcg_bones (pcg.comp specialized with
// the bones) do work only with the bones as unknowns, pcg only without.
enum Kernel {
  kBegin,
  kPredict,
  kVertex,
  kInitial,
  kDiag,
  kPairs,
  kPrecondition,
  kPcg,
  kUpdate,
  kAccept,
  kBlend,
  kNormals,
  kBoneRows,
  kBoneBorder,
  kBoneSchur,
  kBoneCorner,
  kPcgBones,
  kKernelCount
};
const char* kernel_name(Kernel kernel);  // "predict", "assemble_diag", ...

struct SolverKernels {
  std::unique_ptr<KernelSet> set;
  std::array<int, kKernelCount> index{};  // per Kernel: its pipeline in `set`
  uint32_t lanes = 0;                     // invocations per workgroup of every kernel but pcg and update
  // The most CG iterations one dispatch of pcg runs, without and with the bones as unknowns
  // (a call resumes in further dispatches), 0 for no limit. llvmpipe ends a shader's loops
  // after 65,535 rounds in all (208 iterations at the paper's 165 patches, 82 with the bones,
  // at 8 lanes), so on a CPU device the solver measures where (calibrate_pcg) and sets these
  // below it (docs/design.md#pcg-stop).
  uint32_t pcg_slice[2] = {0, 0};
  // pcg dispatches a call of at most `max_pcg` iterations needs.
  uint32_t pcg_dispatches(bool bones, uint32_t max_pcg) const {
    const uint32_t s = pcg_slice[bones];
    return s == 0 || s >= max_pcg ? 1u : (max_pcg + s - 1) / s;
  }
  // pcg's push value for `mode` (gpu::kPcgStart, ...) with the kind's slice.
  uint32_t pcg_push(bool bones, uint32_t mode) const { return mode | pcg_slice[bones] << gpu::kPcgSliceShift; }
  // Workgroups for one invocation per item (assemble_pairs: per patch and pair; precondition:
  // per patch; bone_rows: per sample).
  uint32_t groups(uint32_t items) const { return (items + lanes - 1) / lanes; }
  VkPipeline pipeline(Kernel k) const { return set->pipeline(index[k]); }
};

// A texel-buffer view of the set: its binding, the storage-buffer binding whose buffer it
// views, the texel format, and whether kernels also write through it (a storage texel buffer).
struct TexelView {
  uint32_t binding, buffer;
  VkFormat format;
  bool storage;
};
// Every view, in binding order from gpu::kBindingCount to gpu::kDescriptorCount - 1.
const std::vector<TexelView>& texel_views();

// `lanes`: invocations per workgroup, 0 for the device's choice (VulkanSolverOptions::lanes).
// Fails on a device whose workgroups cannot hold one invocation per patch.
Result<SolverKernels> create_solver_kernels(VulkanContext* context, const DeviceLayout& layout, int lanes);

}  // namespace facesculpt
