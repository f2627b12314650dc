#include "vulkan/transfer.h"

#include <algorithm>
#include <cstring>

namespace facesculpt {

Result<std::unique_ptr<Transfer>> Transfer::create(CommandPool* pool) {
  std::unique_ptr<Transfer> t(new Transfer());
  t->pool_ = pool;
  auto cmd = pool->allocate();
  if (!cmd) return cmd;
  t->cmd_ = *cmd;
  return t;
}

Status Transfer::ensure_staging(Buffer* staging, VkDeviceSize bytes, VkBufferUsageFlags usage, MemoryUse use) {
  if (staging->handle() && staging->size() >= bytes) return Ok{};
  // At least 64 KiB, so that the many small copies of a session share one buffer.
  auto b = pool_->context()->create_buffer(std::max<VkDeviceSize>(bytes, 1 << 16), usage, use);
  if (!b) return b;
  *staging = std::move(*b);
  return Ok{};
}

Status Transfer::write(Buffer& dst, VkDeviceSize offset, const void* data, VkDeviceSize bytes) {
  if (auto st = dst.write(offset, data, bytes); !st) return st;
  tally_.h2d_bytes += bytes;
  return Ok{};
}

Status Transfer::read(const Buffer& src, VkDeviceSize offset, void* data, VkDeviceSize bytes) {
  if (auto st = src.read(offset, data, bytes); !st) return st;
  tally_.d2h_bytes += bytes;
  return Ok{};
}

Status Transfer::upload(Buffer& dst, VkDeviceSize offset, const void* data, VkDeviceSize bytes) {
  if (bytes == 0) return Ok{};
  if (dst.host_visible()) return write(dst, offset, data, bytes);
  if (auto st = ensure_staging(&up_, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryUse::kUpload); !st) return st;
  if (auto st = write(up_, 0, data, bytes); !st) return st;
  const VkBufferCopy region{0, offset, bytes};
  return copy(up_, dst, &region, 1);
}

Status Transfer::download(const Buffer& src, VkDeviceSize offset, void* data, VkDeviceSize bytes) {
  if (auto st = ensure_staging(&down_, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::kReadback); !st) return st;
  const VkBufferCopy region{offset, 0, bytes};
  if (auto st = copy(src, down_, &region, 1); !st) return st;
  return read(down_, 0, data, bytes);
}

Status Transfer::copy(const Buffer& src, const Buffer& dst, const VkBufferCopy* regions, uint32_t count) {
  const VulkanDispatch& vk = pool_->context()->vk();
  if (auto st = begin_commands(vk, cmd_, VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT); !st) return st;
  vk.CmdCopyBuffer(cmd_, src.handle(), dst.handle(), count, regions);
  host_read_barrier(vk, cmd_);  // for download's memcpy; harmless before the others
  if (auto st = end_commands(vk, cmd_); !st) return st;
  return pool_->submit_and_wait(cmd_);
}

}  // namespace facesculpt
