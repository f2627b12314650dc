#include "vulkan/command_pool.h"

namespace facesculpt {

Result<std::unique_ptr<CommandPool>> CommandPool::create(VulkanContext* context) {
  std::unique_ptr<CommandPool> p(new CommandPool());
  p->context_ = context;
  const VulkanDispatch& vk = context->vk();
  VkCommandPoolCreateInfo pci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pci.queueFamilyIndex = context->queue_family();
  if (VkResult r = vk.CreateCommandPool(context->device(), &pci, nullptr, &p->pool_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkCreateCommandPool", r);
  VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  if (VkResult r = vk.CreateFence(context->device(), &fci, nullptr, &p->fence_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkCreateFence", r);
  return p;
}

CommandPool::~CommandPool() {
  const VulkanDispatch& vk = context_->vk();
  VkDevice d = context_->device();
  // Only after a failed wait can our work still run; if this wait fails too the device is
  // lost and nothing runs any more, so there is nothing left to wait for.
  if (pending_ && vk.WaitForFences(d, 1, &fence_, VK_TRUE, UINT64_MAX) != VK_SUCCESS) pending_ = false;
  if (fence_) vk.DestroyFence(d, fence_, nullptr);
  if (pool_) vk.DestroyCommandPool(d, pool_, nullptr);  // frees its command buffers
}

Result<VkCommandBuffer> CommandPool::allocate() {
  const VulkanDispatch& vk = context_->vk();
  VkCommandBufferAllocateInfo cai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  cai.commandPool = pool_;
  cai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  cai.commandBufferCount = 1;
  VkCommandBuffer cmd = VK_NULL_HANDLE;
  if (VkResult r = vk.AllocateCommandBuffers(context_->device(), &cai, &cmd); r != VK_SUCCESS)
    return vk_fail("vulkan: vkAllocateCommandBuffers", r);
  return cmd;
}

Status CommandPool::submit(VkCommandBuffer cmd) {
  if (pending_) return fail("vulkan: a submission is still running (wait for it first)");
  const VulkanDispatch& vk = context_->vk();
  VkDevice d = context_->device();
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  if (VkResult r = vk.ResetFences(d, 1, &fence_); r != VK_SUCCESS) return vk_fail("vulkan: vkResetFences", r);
  if (VkResult r = vk.QueueSubmit(context_->queue(), 1, &si, fence_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkQueueSubmit", r);
  pending_ = true;
  return Ok{};
}

Result<bool> CommandPool::poll() {
  if (!pending_) return true;
  const VkResult r = context_->vk().GetFenceStatus(context_->device(), fence_);
  if (r == VK_NOT_READY) return false;
  // Done, or failed: a failed status or wait is a lost device (the only error either returns
  // besides memory), whose submission will never finish, so none is pending and the next may go.
  pending_ = false;
  if (r != VK_SUCCESS) return vk_fail("vulkan: vkGetFenceStatus", r);
  return true;
}

Status CommandPool::wait() {
  if (!pending_) return Ok{};
  const VkResult r = context_->vk().WaitForFences(context_->device(), 1, &fence_, VK_TRUE, UINT64_MAX);
  pending_ = false;  // as in poll()
  if (r != VK_SUCCESS) return vk_fail("vulkan: vkWaitForFences", r);
  return Ok{};
}

Status CommandPool::submit_and_wait(VkCommandBuffer cmd) {
  if (auto st = submit(cmd); !st) return st;
  return wait();
}

Status begin_commands(const VulkanDispatch& vk, VkCommandBuffer cmd, VkCommandBufferUsageFlags flags) {
  if (VkResult r = vk.ResetCommandBuffer(cmd, 0); r != VK_SUCCESS) return vk_fail("vulkan: vkResetCommandBuffer", r);
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = flags;
  if (VkResult r = vk.BeginCommandBuffer(cmd, &bi); r != VK_SUCCESS) return vk_fail("vulkan: vkBeginCommandBuffer", r);
  return Ok{};
}

Status end_commands(const VulkanDispatch& vk, VkCommandBuffer cmd) {
  if (VkResult r = vk.EndCommandBuffer(cmd); r != VK_SUCCESS) return vk_fail("vulkan: vkEndCommandBuffer", r);
  return Ok{};
}

void host_read_barrier(const VulkanDispatch& vk, VkCommandBuffer cmd) {
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vk.CmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                        VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
}

}  // namespace facesculpt
