// Host <-> device copies: straight into mapped memory where a buffer is host-visible, else
// through a staging buffer (grown to the largest copy so far) and a blocking submission.
#pragma once

#include <vulkan/vulkan.h>

#include <memory>

#include "result.h"
#include "vulkan/command_pool.h"
#include "vulkan/vulkan_context.h"

namespace facesculpt {

class Transfer {
 public:
  // `pool` must outlive the transfer.
  static Result<std::unique_ptr<Transfer>> create(CommandPool* pool);

  // `bytes` from `data` to `dst` at `offset`.
  Status upload(const Buffer& dst, VkDeviceSize offset, const void* data, VkDeviceSize bytes);
  // `bytes` from `src` at `offset` to `data`.
  Status download(const Buffer& src, VkDeviceSize offset, void* data, VkDeviceSize bytes);
  // Device-side copies from `src` to `dst`, nothing through the host.
  Status copy(const Buffer& src, const Buffer& dst, const VkBufferCopy* regions, uint32_t count);

 private:
  Transfer() = default;
  Status ensure_staging(Buffer* staging, VkDeviceSize bytes, VkBufferUsageFlags usage, MemoryUse use);
  CommandPool* pool_ = nullptr;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  Buffer up_, down_;  // staging: host -> device, device -> host
};

}  // namespace facesculpt
