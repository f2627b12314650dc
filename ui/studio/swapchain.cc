#include "swapchain.h"

#include <algorithm>
#include <cstdio>
#include <string>

#include "vk_check.h"

namespace facesculpt {

Result<std::unique_ptr<Swapchain>> Swapchain::create(VulkanContext* ctx, VkSurfaceKHR surface, int width, int height) {
  VkBool32 supported = VK_FALSE;
  if (auto st = studio_check(
          vkGetPhysicalDeviceSurfaceSupportKHR(ctx->physical_device(), ctx->queue_family(), surface, &supported),
          "vkGetPhysicalDeviceSurfaceSupportKHR");
      !st)
    return fail(st.error());
  if (!supported) return fail("studio: the device's queue cannot present to this window");
  std::unique_ptr<Swapchain> s(new Swapchain());
  s->ctx_ = ctx;
  s->surface_ = surface;
  VkSemaphoreCreateInfo si{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
  for (VkSemaphore* sem : {&s->acquired_, &s->rendered_})
    if (auto st = studio_check(vkCreateSemaphore(ctx->device(), &si, nullptr, sem), "vkCreateSemaphore"); !st)
      return fail(st.error());
  if (auto st = s->recreate(width, height); !st) return fail(st.error());
  return s;
}

Swapchain::~Swapchain() {
  if (!ctx_) return;
  if (VkResult r = vkDeviceWaitIdle(ctx_->device()); r != VK_SUCCESS)  // a destructor: reported, not passed up
    std::fprintf(stderr, "facesculpt-studio: vkDeviceWaitIdle: %s\n", vk_result_name(r));
  destroy();
  vkDestroySemaphore(ctx_->device(), acquired_, nullptr);
  vkDestroySemaphore(ctx_->device(), rendered_, nullptr);
}

void Swapchain::destroy() {
  if (swapchain_) vkDestroySwapchainKHR(ctx_->device(), swapchain_, nullptr);
  swapchain_ = VK_NULL_HANDLE;
  images_.clear();
}

Status Swapchain::recreate(int width, int height) {
  if (auto st = studio_check(vkDeviceWaitIdle(ctx_->device()), "vkDeviceWaitIdle"); !st) return st;
  VkSurfaceCapabilitiesKHR caps;
  VkPhysicalDevice pd = ctx_->physical_device();
  if (auto st = studio_check(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(pd, surface_, &caps),
                             "vkGetPhysicalDeviceSurfaceCapabilitiesKHR");
      !st)
    return st;
  uint32_t n = 0;
  if (auto st = studio_check(vkGetPhysicalDeviceSurfaceFormatsKHR(pd, surface_, &n, nullptr),
                             "vkGetPhysicalDeviceSurfaceFormatsKHR");
      !st)
    return st;
  std::vector<VkSurfaceFormatKHR> formats(n);
  if (VkResult r = vkGetPhysicalDeviceSurfaceFormatsKHR(pd, surface_, &n, formats.data());
      r != VK_SUCCESS && r != VK_INCOMPLETE)
    return vk_fail("studio: vkGetPhysicalDeviceSurfaceFormatsKHR", r);
  formats.resize(n);
  if (formats.empty()) return fail("studio: the window offers no surface format");
  VkSurfaceFormatKHR format = formats[0];
  for (const auto& f : formats)
    if (f.format == VK_FORMAT_B8G8R8A8_UNORM || f.format == VK_FORMAT_R8G8B8A8_UNORM) format = f;
  if (!(caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_DST_BIT))
    return fail("studio: the window's images cannot be copied into");
  extent_ = caps.currentExtent.width != UINT32_MAX
                ? caps.currentExtent
                : VkExtent2D{std::clamp(uint32_t(width), caps.minImageExtent.width, caps.maxImageExtent.width),
                             std::clamp(uint32_t(height), caps.minImageExtent.height, caps.maxImageExtent.height)};
  VkSwapchainKHR old = swapchain_;
  VkSwapchainCreateInfoKHR ci{VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR};
  ci.surface = surface_;
  ci.minImageCount = std::max(caps.minImageCount, 2u);
  if (caps.maxImageCount) ci.minImageCount = std::min(ci.minImageCount, caps.maxImageCount);
  ci.imageFormat = format.format;
  ci.imageColorSpace = format.colorSpace;
  ci.imageExtent = extent_;
  ci.imageArrayLayers = 1;
  ci.imageUsage = VK_IMAGE_USAGE_TRANSFER_DST_BIT;
  ci.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
  ci.preTransform = caps.currentTransform;
  ci.compositeAlpha = VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR;
  ci.presentMode = VK_PRESENT_MODE_FIFO_KHR;
  ci.clipped = VK_TRUE;
  ci.oldSwapchain = old;
  if (VkResult r = vkCreateSwapchainKHR(ctx_->device(), &ci, nullptr, &swapchain_); r != VK_SUCCESS)
    return vk_fail("studio: vkCreateSwapchainKHR", r);
  if (old) vkDestroySwapchainKHR(ctx_->device(), old, nullptr);
  if (auto st =
          studio_check(vkGetSwapchainImagesKHR(ctx_->device(), swapchain_, &n, nullptr), "vkGetSwapchainImagesKHR");
      !st)
    return st;
  images_.resize(n);
  return studio_check(vkGetSwapchainImagesKHR(ctx_->device(), swapchain_, &n, images_.data()),
                      "vkGetSwapchainImagesKHR");
}

Result<bool> Swapchain::present(VkCommandBuffer cmd, VkImage source, int sw, int sh, VkFence fence) {
  uint32_t index = 0;
  VkResult r = vkAcquireNextImageKHR(ctx_->device(), swapchain_, UINT64_MAX, acquired_, VK_NULL_HANDLE, &index);
  if (r == VK_ERROR_OUT_OF_DATE_KHR) {
    if (auto st = studio_check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer"); !st) return fail(st.error());
    return false;
  }
  if (r != VK_SUCCESS && r != VK_SUBOPTIMAL_KHR) return vk_fail("studio: vkAcquireNextImageKHR", r);
  VkImage dst = images_[index];
  auto transition = [&](VkImageLayout from, VkImageLayout to, VkAccessFlags src, VkAccessFlags dst_access,
                        VkPipelineStageFlags s0, VkPipelineStageFlags s1) {
    VkImageMemoryBarrier b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
    b.oldLayout = from;
    b.newLayout = to;
    b.srcAccessMask = src;
    b.dstAccessMask = dst_access;
    b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.image = dst;
    b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCmdPipelineBarrier(cmd, s0, s1, 0, 0, nullptr, 0, nullptr, 1, &b);
  };
  transition(VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 0, VK_ACCESS_TRANSFER_WRITE_BIT,
             VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT);
  VkImageBlit blit{};
  blit.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  blit.srcOffsets[1] = {sw, sh, 1};
  blit.dstSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  blit.dstOffsets[1] = {int(extent_.width), int(extent_.height), 1};
  vkCmdBlitImage(cmd, source, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, dst, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &blit,
                 VK_FILTER_NEAREST);
  transition(VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR, VK_ACCESS_TRANSFER_WRITE_BIT, 0,
             VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT);
  if (auto st = studio_check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer"); !st) return fail(st.error());
  const VkPipelineStageFlags wait = VK_PIPELINE_STAGE_TRANSFER_BIT;
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.waitSemaphoreCount = 1;
  si.pWaitSemaphores = &acquired_;
  si.pWaitDstStageMask = &wait;
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  si.signalSemaphoreCount = 1;
  si.pSignalSemaphores = &rendered_;
  if (auto st = studio_check(vkResetFences(ctx_->device(), 1, &fence), "vkResetFences"); !st) return fail(st.error());
  if (VkResult q = vkQueueSubmit(ctx_->queue(), 1, &si, fence); q != VK_SUCCESS)
    return vk_fail("studio: vkQueueSubmit", q);
  VkPresentInfoKHR pi{VK_STRUCTURE_TYPE_PRESENT_INFO_KHR};
  pi.waitSemaphoreCount = 1;
  pi.pWaitSemaphores = &rendered_;
  pi.swapchainCount = 1;
  pi.pSwapchains = &swapchain_;
  pi.pImageIndices = &index;
  VkResult p = vkQueuePresentKHR(ctx_->queue(), &pi);
  if (auto st = studio_check(vkWaitForFences(ctx_->device(), 1, &fence, VK_TRUE, UINT64_MAX), "vkWaitForFences"); !st)
    return fail(st.error());
  if (p == VK_ERROR_OUT_OF_DATE_KHR || p == VK_SUBOPTIMAL_KHR || r == VK_SUBOPTIMAL_KHR) return false;
  if (p != VK_SUCCESS) return vk_fail("studio: vkQueuePresentKHR", p);
  return true;
}

}  // namespace facesculpt
