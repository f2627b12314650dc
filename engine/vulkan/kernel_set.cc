#include "vulkan/kernel_set.h"

#include <algorithm>

#include "vulkan/vulkan_context.h"

namespace facesculpt {

Result<std::unique_ptr<KernelSet>> KernelSet::create(const VulkanDispatch* vk_table, VkDevice device,
                                                     const std::vector<VkDescriptorType>& types, uint32_t push_bytes) {
  std::unique_ptr<KernelSet> k(new KernelSet());
  const VulkanDispatch& vk = *vk_table;
  k->vk_ = vk_table;
  k->device_ = device;
  k->types_ = types;
  const uint32_t bindings = static_cast<uint32_t>(types.size());
  std::vector<VkDescriptorSetLayoutBinding> b(bindings);
  std::vector<VkDescriptorPoolSize> sizes;
  for (uint32_t i = 0; i < bindings; ++i) {
    b[i] = {i, types[i], 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
    auto same = [&](const VkDescriptorPoolSize& s) { return s.type == types[i]; };
    if (auto it = std::find_if(sizes.begin(), sizes.end(), same); it != sizes.end()) ++it->descriptorCount;
    else sizes.push_back({types[i], 1});
  }
  VkDescriptorSetLayoutCreateInfo lci{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  lci.bindingCount = bindings;
  lci.pBindings = b.data();
  if (VkResult r = vk.CreateDescriptorSetLayout(device, &lci, nullptr, &k->set_layout_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkCreateDescriptorSetLayout", r);
  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_bytes};
  VkPipelineLayoutCreateInfo pci{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  pci.setLayoutCount = 1;
  pci.pSetLayouts = &k->set_layout_;
  pci.pushConstantRangeCount = push_bytes ? 1 : 0;
  pci.pPushConstantRanges = &range;
  if (VkResult r = vk.CreatePipelineLayout(device, &pci, nullptr, &k->layout_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkCreatePipelineLayout", r);
  VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dpi.maxSets = 1;
  dpi.poolSizeCount = static_cast<uint32_t>(sizes.size());
  dpi.pPoolSizes = sizes.data();
  if (VkResult r = vk.CreateDescriptorPool(device, &dpi, nullptr, &k->pool_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkCreateDescriptorPool", r);
  VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  ai.descriptorPool = k->pool_;
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &k->set_layout_;
  if (VkResult r = vk.AllocateDescriptorSets(device, &ai, &k->set_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkAllocateDescriptorSets", r);
  return k;
}

KernelSet::~KernelSet() {
  for (VkPipeline p : pipelines_) vk_->DestroyPipeline(device_, p, nullptr);
  if (pool_) vk_->DestroyDescriptorPool(device_, pool_, nullptr);
  if (layout_) vk_->DestroyPipelineLayout(device_, layout_, nullptr);
  if (set_layout_) vk_->DestroyDescriptorSetLayout(device_, set_layout_, nullptr);
}

Result<int> KernelSet::add(const std::string& name, const std::vector<uint32_t>& words,
                           const std::vector<uint32_t>& spec) {
  VkShaderModuleCreateInfo smi{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  smi.codeSize = words.size() * 4;
  smi.pCode = words.data();
  VkShaderModule module;
  if (VkResult r = vk_->CreateShaderModule(device_, &smi, nullptr, &module); r != VK_SUCCESS)
    return vk_fail("vulkan: vkCreateShaderModule(" + name + ")", r);
  std::vector<VkSpecializationMapEntry> entries(spec.size());
  for (uint32_t i = 0; i < spec.size(); ++i) entries[i] = {i, i * 4, 4};
  VkSpecializationInfo si{static_cast<uint32_t>(entries.size()), entries.data(), spec.size() * 4, spec.data()};
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  ci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  ci.stage.module = module;
  ci.stage.pName = "main";
  ci.stage.pSpecializationInfo = spec.empty() ? nullptr : &si;
  ci.layout = layout_;
  VkPipeline pipeline;
  VkResult r = vk_->CreateComputePipelines(device_, VK_NULL_HANDLE, 1, &ci, nullptr, &pipeline);
  vk_->DestroyShaderModule(device_, module, nullptr);
  if (r != VK_SUCCESS) return vk_fail("vulkan: vkCreateComputePipelines(" + name + ")", r);
  pipelines_.push_back(pipeline);
  names_.push_back(name);
  return static_cast<int>(pipelines_.size()) - 1;
}

void KernelSet::bind(uint32_t binding, VkBuffer buffer) {
  VkDescriptorBufferInfo info{buffer, 0, VK_WHOLE_SIZE};
  VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
  w.dstSet = set_;
  w.dstBinding = binding;
  w.descriptorCount = 1;
  w.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
  w.pBufferInfo = &info;
  vk_->UpdateDescriptorSets(device_, 1, &w, 0, nullptr);
}

void KernelSet::bind(uint32_t binding, VkBufferView view) {
  VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
  w.dstSet = set_;
  w.dstBinding = binding;
  w.descriptorCount = 1;
  w.descriptorType = types_[binding];
  w.pTexelBufferView = &view;
  vk_->UpdateDescriptorSets(device_, 1, &w, 0, nullptr);
}

void compute_barrier(const VulkanDispatch& vk, VkCommandBuffer cmd) {
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_INDIRECT_COMMAND_READ_BIT |
                     VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  vk.CmdPipelineBarrier(
      cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1,
      &mb, 0, nullptr, 0, nullptr);
}

}  // namespace facesculpt
