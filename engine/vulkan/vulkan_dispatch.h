// The Vulkan functions one context calls, loaded through the vkGetInstanceProcAddr it was
// given (a host's, which may stand between the library and the driver, or the loader's), and
// held by that context alone: two contexts from two hosts in one process each call their own
// host's functions (docs/design.md#vulkan-dispatch). Nothing here is process-global.
#pragma once

#include "result.h"
#include "vulkan/vulkan_api.h"

namespace facesculpt {

// Loaded with a null instance.
#define FACESCULPT_VK_GLOBAL_FUNCTIONS(X) X(CreateInstance) X(EnumerateInstanceLayerProperties)

// The X-macro lists as written: clang-format lays them out differently on each run.
// clang-format off
// Loaded with the instance.
#define FACESCULPT_VK_INSTANCE_FUNCTIONS(X)                                                                    \
  X(DestroyInstance) X(EnumeratePhysicalDevices) X(GetPhysicalDeviceProperties) X(GetPhysicalDeviceProperties2) \
  X(GetPhysicalDeviceMemoryProperties) X(GetPhysicalDeviceQueueFamilyProperties)                                \
  X(GetPhysicalDeviceFormatProperties) X(CreateDevice) X(GetDeviceProcAddr)

// Loaded with the instance where the debug-utils extension is enabled (validation), else null.
#define FACESCULPT_VK_DEBUG_FUNCTIONS(X) X(CreateDebugUtilsMessengerEXT) X(DestroyDebugUtilsMessengerEXT)

// Loaded with the device, through the instance's vkGetDeviceProcAddr.
#define FACESCULPT_VK_DEVICE_FUNCTIONS(X)                                                                      \
  X(DestroyDevice) X(GetDeviceQueue) X(DeviceWaitIdle) X(CreateBuffer) X(DestroyBuffer)                       \
  X(GetBufferMemoryRequirements) X(AllocateMemory) X(FreeMemory) X(BindBufferMemory) X(MapMemory)              \
  X(CreateBufferView) X(DestroyBufferView) X(CreateCommandPool) X(DestroyCommandPool) X(AllocateCommandBuffers) \
  X(CreateFence) X(DestroyFence) X(ResetFences) X(WaitForFences) X(GetFenceStatus) X(QueueSubmit)               \
  X(ResetCommandBuffer) X(BeginCommandBuffer) X(EndCommandBuffer) X(CmdPipelineBarrier) X(CmdCopyBuffer)        \
  X(CmdBindDescriptorSets) X(CmdBindPipeline) X(CmdPushConstants) X(CmdDispatch) X(CmdDispatchIndirect)         \
  X(CmdWriteTimestamp) X(CmdResetQueryPool) X(CreateQueryPool) X(DestroyQueryPool) X(GetQueryPoolResults)       \
  X(CreateDescriptorSetLayout) X(DestroyDescriptorSetLayout) X(CreatePipelineLayout) X(DestroyPipelineLayout)   \
  X(CreateDescriptorPool) X(DestroyDescriptorPool) X(AllocateDescriptorSets) X(UpdateDescriptorSets)            \
  X(CreateShaderModule) X(DestroyShaderModule) X(CreateComputePipelines) X(DestroyPipeline)
// clang-format on

// vk.CmdDispatch(cmd, x, y, z) calls this context's vkCmdDispatch.
struct VulkanDispatch {
  PFN_vkGetInstanceProcAddr GetInstanceProcAddr = nullptr;
#define FACESCULPT_VK_MEMBER(name) PFN_vk##name name = nullptr;
  FACESCULPT_VK_GLOBAL_FUNCTIONS(FACESCULPT_VK_MEMBER)
  FACESCULPT_VK_INSTANCE_FUNCTIONS(FACESCULPT_VK_MEMBER)
  FACESCULPT_VK_DEBUG_FUNCTIONS(FACESCULPT_VK_MEMBER)
  FACESCULPT_VK_DEVICE_FUNCTIONS(FACESCULPT_VK_MEMBER)
#undef FACESCULPT_VK_MEMBER

  // Each fails naming the first function the proc-addr does not give. load_global's null:
  // the loader's (loader_proc_addr).
  Status load_global(PFN_vkGetInstanceProcAddr get_instance_proc_addr);
  Status load_instance(VkInstance instance, bool debug_utils);
  Status load_device(VkDevice device);
};

// The vkGetInstanceProcAddr of the Vulkan loader this build reaches: the one it links, or (the
// shared C library, vulkan_api.h) libvulkan.so.1 found at run time; null with why when absent.
Result<PFN_vkGetInstanceProcAddr> loader_proc_addr();

}  // namespace facesculpt
