// Command buffers on the context's one queue, recorded once and replayed, and one submission
// at a time on one fence: the solver reads what the device decided after every submission.
// A submission can be waited for (submit_and_wait) or polled (submit, then poll), so that a
// host's frame loop need not block on a solve.
#pragma once

#include <memory>

#include "result.h"
#include "vulkan/vulkan_api.h"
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
  // Starts `cmd` (refused while another submission runs); poll() says whether it is done
  // without blocking, wait() blocks until it is. Both are true / Ok with nothing running.
  Status submit(VkCommandBuffer cmd);
  Result<bool> poll();
  Status wait();
  bool pending() const { return pending_; }
  VulkanContext* context() const { return context_; }

 private:
  CommandPool() = default;
  VulkanContext* context_ = nullptr;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  bool pending_ = false;  // submitted, not yet seen done
};

// Resets `cmd` and begins recording it.
Status begin_commands(const VulkanDispatch& vk, VkCommandBuffer cmd, VkCommandBufferUsageFlags flags = 0);
Status end_commands(const VulkanDispatch& vk, VkCommandBuffer cmd);
// Shader and transfer writes before it visible to the host once the submission's fence is
// signalled (for reads through mapped memory).
void host_read_barrier(const VulkanDispatch& vk, VkCommandBuffer cmd);

}  // namespace facesculpt
