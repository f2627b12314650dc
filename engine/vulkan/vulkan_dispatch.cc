#include "vulkan/vulkan_dispatch.h"

#include <string>

namespace facesculpt {
namespace {

template <class F>
Status load(F* slot, PFN_vkVoidFunction f, const char* name) {
  if (!f) return fail(std::string("vulkan: the host's proc-addr gives no ") + name);
  *slot = reinterpret_cast<F>(f);
  return Ok{};
}

}  // namespace

Status VulkanDispatch::load_global(PFN_vkGetInstanceProcAddr given) {
  auto gipa = given ? Result<PFN_vkGetInstanceProcAddr>(given) : loader_proc_addr();
  if (!gipa) return gipa;
  GetInstanceProcAddr = *gipa;
#define FACESCULPT_VK_LOAD(name) \
  if (auto st = load(&name, GetInstanceProcAddr(VK_NULL_HANDLE, "vk" #name), "vk" #name); !st) return st;
  FACESCULPT_VK_GLOBAL_FUNCTIONS(FACESCULPT_VK_LOAD)
#undef FACESCULPT_VK_LOAD
  return Ok{};
}

Status VulkanDispatch::load_instance(VkInstance instance, bool debug_utils) {
  if (!GetInstanceProcAddr) return fail("vulkan: load_instance before load_global");
#define FACESCULPT_VK_LOAD(name) \
  if (auto st = load(&name, GetInstanceProcAddr(instance, "vk" #name), "vk" #name); !st) return st;
  FACESCULPT_VK_INSTANCE_FUNCTIONS(FACESCULPT_VK_LOAD)
  if (debug_utils) { FACESCULPT_VK_DEBUG_FUNCTIONS(FACESCULPT_VK_LOAD) }
#undef FACESCULPT_VK_LOAD
  return Ok{};
}

Status VulkanDispatch::load_device(VkDevice device) {
  if (!GetDeviceProcAddr) return fail("vulkan: load_device before load_instance");
#define FACESCULPT_VK_LOAD(name) \
  if (auto st = load(&name, GetDeviceProcAddr(device, "vk" #name), "vk" #name); !st) return st;
  FACESCULPT_VK_DEVICE_FUNCTIONS(FACESCULPT_VK_LOAD)
#undef FACESCULPT_VK_LOAD
  return Ok{};
}

Result<PFN_vkGetInstanceProcAddr> loader_proc_addr() {
#ifdef FACESCULPT_VOLK
  // volk finds libvulkan.so.1 and keeps its vkGetInstanceProcAddr; the table here is ours alone.
  if (VkResult r = volkInitialize(); r != VK_SUCCESS) return fail("vulkan: no Vulkan loader (libvulkan.so.1) found");
  return vkGetInstanceProcAddr;
#else
  return &vkGetInstanceProcAddr;
#endif
}

}  // namespace facesculpt
