// Command buffers on the context's one queue, recorded once and replayed, and a blocking
// submit: the solver reads what the device decided after every submission, so one fence
// serves them all.
#pragma once

#include <vulkan/vulkan.h>

#include <memory>

#include "result.h"
#include "vulkan/vulkan_context.h"

namespace facesculpt {

class CommandPool {
 public:
  // `context` must outlive the pool.
  static Result<std::unique_ptr<CommandPool>> create(VulkanContext* context);
  ~CommandPool();  // waits for a submission still running
  CommandPool(const CommandPool&) = delete;
  CommandPool& operator=(const CommandPool&) = delete;

  // A resettable primary command buffer, freed with the pool.
  Result<VkCommandBuffer> allocate();
  // Runs `cmd` on the queue and waits until it is done.
  Status submit_and_wait(VkCommandBuffer cmd);
  VulkanContext* context() const { return context_; }

 private:
  CommandPool() = default;
  VulkanContext* context_ = nullptr;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  bool pending_ = false;  // submitted, not yet seen done
};

// Resets `cmd` and begins recording it.
Status begin_commands(VkCommandBuffer cmd, VkCommandBufferUsageFlags flags = 0);
Status end_commands(VkCommandBuffer cmd);
// Shader and transfer writes before it visible to the host once the submission's fence is
// signalled (for reads through mapped memory).
void host_read_barrier(VkCommandBuffer cmd);

}  // namespace facesculpt
