// The studio window's swapchain: the renderer's offscreen frame is blitted into its image and
// presented (so one renderer serves the window and screenshots alike).
#pragma once

#include <vulkan/vulkan.h>

#include <memory>
#include <vector>

#include "vulkan/vulkan_context.h"

namespace facesculpt {

class Swapchain {
 public:
  static Result<std::unique_ptr<Swapchain>> create(VulkanContext* ctx, VkSurfaceKHR surface, int width, int height);
  ~Swapchain();
  Status recreate(int width, int height);
  int width() const { return int(extent_.width); }
  int height() const { return int(extent_.height); }
  // Records into `cmd` the copy of `source` (TRANSFER_SRC_OPTIMAL, source_w x source_h) into
  // the acquired image, then submits `cmd` and presents. False when the swapchain must be
  // recreated (out of date, or suboptimal).
  Result<bool> present(VkCommandBuffer cmd, VkImage source, int source_w, int source_h, VkFence fence);

 private:
  Swapchain() = default;
  void destroy();
  VulkanContext* ctx_ = nullptr;
  VkSurfaceKHR surface_ = VK_NULL_HANDLE;
  VkSwapchainKHR swapchain_ = VK_NULL_HANDLE;
  VkExtent2D extent_{};
  std::vector<VkImage> images_;
  VkSemaphore acquired_ = VK_NULL_HANDLE, rendered_ = VK_NULL_HANDLE;
};

}  // namespace facesculpt
