// Host <-> device copies: straight into mapped memory where a buffer is host-visible, else
// through a staging buffer (grown to the largest copy so far) and a blocking submission.
// It tallies the bytes it moves, at the Buffer::write / read it makes: a user's figure (the
// solver's traffic) and the context's own count must agree.
#pragma once

#include <memory>

#include "result.h"
#include "vulkan/command_pool.h"
#include "vulkan/vulkan_api.h"
#include "vulkan/vulkan_context.h"

namespace facesculpt {

class Transfer {
 public:
  // `pool` must outlive the transfer.
  static Result<std::unique_ptr<Transfer>> create(CommandPool* pool);

  // `bytes` from `data` to `dst` at `offset`.
  Status upload(Buffer& dst, VkDeviceSize offset, const void* data, VkDeviceSize bytes);
  // `bytes` from `src` at `offset` to `data`.
  Status download(const Buffer& src, VkDeviceSize offset, void* data, VkDeviceSize bytes);
  // Host-visible buffers only: `bytes` written or read in place (a small per-solve input, a flag).
  Status write(Buffer& dst, VkDeviceSize offset, const void* data, VkDeviceSize bytes);
  Status read(const Buffer& src, VkDeviceSize offset, void* data, VkDeviceSize bytes);
  // Device-side copies from `src` to `dst`, nothing through the host.
  Status copy(const Buffer& src, const Buffer& dst, const VkBufferCopy* regions, uint32_t count);

  // Bytes moved so far by the calls above, each way.
  const HostTraffic& tally() const { return tally_; }

 private:
  Transfer() = default;
  Status ensure_staging(Buffer* staging, VkDeviceSize bytes, VkBufferUsageFlags usage, MemoryUse use);
  CommandPool* pool_ = nullptr;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  Buffer up_, down_;  // staging: host -> device, device -> host
  HostTraffic tally_;
};

}  // namespace facesculpt
