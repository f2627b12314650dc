// Compute pipelines that share one descriptor set (storage buffers and texel-buffer views) and
// one push-constant range: the solver's kernels all see the same buffers (binding i is the same
// descriptor in every shader), so a recorded command buffer binds one set once.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "result.h"
#include "vulkan/vulkan_api.h"
#include "vulkan/vulkan_dispatch.h"

namespace facesculpt {

class KernelSet {
 public:
  // Binding i of type types[i] (VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, _UNIFORM_TEXEL_BUFFER or
  // _STORAGE_TEXEL_BUFFER); `push_bytes` of push constants.
  // `vk` (the context's) must outlive the set.
  static Result<std::unique_ptr<KernelSet>> create(const VulkanDispatch* vk, VkDevice device,
                                                   const std::vector<VkDescriptorType>& types, uint32_t push_bytes);
  ~KernelSet();
  KernelSet(const KernelSet&) = delete;
  KernelSet& operator=(const KernelSet&) = delete;

  // A compute pipeline from SPIR-V `words` with specialization constants 0..n-1 = `spec`
  // (32-bit each). Returns the kernel's index.
  Result<int> add(const std::string& name, const std::vector<uint32_t>& words, const std::vector<uint32_t>& spec);
  // Points storage-buffer binding `binding` at `buffer` (whole range), or a texel-buffer
  // binding at `view`. Invalidates recorded command buffers that use the set, as Vulkan says.
  void bind(uint32_t binding, VkBuffer buffer);
  void bind(uint32_t binding, VkBufferView view);

  VkPipeline pipeline(int kernel) const { return pipelines_[kernel]; }
  const std::string& name(int kernel) const { return names_[kernel]; }
  VkPipelineLayout layout() const { return layout_; }
  VkDescriptorSet set() const { return set_; }
  uint64_t pipelines_created() const { return pipelines_.size(); }

 private:
  KernelSet() = default;
  const VulkanDispatch* vk_ = nullptr;
  VkDevice device_ = VK_NULL_HANDLE;
  std::vector<VkDescriptorType> types_;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkDescriptorPool pool_ = VK_NULL_HANDLE;
  VkDescriptorSet set_ = VK_NULL_HANDLE;
  std::vector<VkPipeline> pipelines_;
  std::vector<std::string> names_;
};

// Every compute write before it visible to every compute read and indirect-argument read after.
void compute_barrier(const VulkanDispatch& vk, VkCommandBuffer cmd);

}  // namespace facesculpt
