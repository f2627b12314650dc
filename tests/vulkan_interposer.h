// A host that stands between the library and its Vulkan calls, as an engine's layer or a
// capture tool does: its vkGetInstanceProcAddr forwards every function to the loader but a few,
// which it wraps to give what a real GPU gives and lavapipe does not:
//   - a lost device: the Nth vkQueueSubmit, vkWaitForFences or vkGetFenceStatus after arm()
//     returns VK_ERROR_DEVICE_LOST, and so does every later one (a lost device stays lost);
//   - discrete memory: the device-local memory types are no longer host-visible, and
//     host-visible copies of them that are not device-local are added (a desktop GPU's heaps).
// Each Interposer<Id> is one host with its own state, so that two in one process are two
// hosts. The library sees only the proc-addr (VulkanContext::External, fs_vulkan_device).
#pragma once

#include <vulkan/vulkan.h>

#include <cstring>

namespace facesculpt::testing {

enum class LostAt { kNone, kSubmit, kWait, kStatus };

struct InterposerState {
  LostAt at = LostAt::kNone;
  int countdown = 0;  // calls of `at` left before the loss
  bool lost = false;  // once lost, every submission, wait and status answers VK_ERROR_DEVICE_LOST
  bool discrete = false;
  int submits = 0, waits = 0, statuses = 0;  // calls seen, whatever they answered
  uint32_t real_types = 1;                   // the driver's memory types
};

template <int Id>
class Interposer {
 public:
  static InterposerState& state() {
    static InterposerState s;
    return s;
  }
  static void reset() { state() = InterposerState{}; }
  // The `n`th call (1 = the next) of `at` loses the device.
  static void arm(LostAt at, int n) {
    state().at = at;
    state().countdown = n;
  }
  static PFN_vkGetInstanceProcAddr proc_addr() { return &get_instance_proc_addr; }

 private:
  // Whether this call of `what` is lost: the armed one, or any after a loss.
  static bool loses(LostAt what) {
    InterposerState& s = state();
    if (s.lost) return true;
    if (s.at != what || --s.countdown > 0) return false;
    s.lost = true;
    return true;
  }
  // A real device would have stopped; lavapipe is still running what was submitted, so wait
  // for it (bounded) before answering, so that nothing it still uses is destroyed under it.
  static void drain(VkDevice device, uint32_t count, const VkFence* fences) {
    if (count) vkWaitForFences(device, count, fences, VK_TRUE, 10'000'000'000ull);
  }

  static VKAPI_ATTR VkResult VKAPI_CALL queue_submit(VkQueue q, uint32_t n, const VkSubmitInfo* s, VkFence f) {
    ++state().submits;
    if (loses(LostAt::kSubmit)) return VK_ERROR_DEVICE_LOST;
    return vkQueueSubmit(q, n, s, f);
  }
  static VKAPI_ATTR VkResult VKAPI_CALL wait_for_fences(VkDevice d, uint32_t n, const VkFence* f, VkBool32 all,
                                                        uint64_t timeout) {
    ++state().waits;
    if (loses(LostAt::kWait)) {
      drain(d, n, f);
      return VK_ERROR_DEVICE_LOST;
    }
    return vkWaitForFences(d, n, f, all, timeout);
  }
  static VKAPI_ATTR VkResult VKAPI_CALL get_fence_status(VkDevice d, VkFence f) {
    ++state().statuses;
    if (loses(LostAt::kStatus)) {
      drain(d, 1, &f);
      return VK_ERROR_DEVICE_LOST;
    }
    return vkGetFenceStatus(d, f);
  }

  // Discrete memory: real type t becomes type t (device-local, not host-visible) and, when it
  // was host-visible, type T + t (host-visible, not device-local), T the real count.
  static VKAPI_ATTR void VKAPI_CALL memory_properties(VkPhysicalDevice pd, VkPhysicalDeviceMemoryProperties* m) {
    vkGetPhysicalDeviceMemoryProperties(pd, m);
    const uint32_t T = m->memoryTypeCount;
    state().real_types = T;
    if (!state().discrete) return;
    const VkMemoryPropertyFlags host =
        VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT | VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
    for (uint32_t t = 0; t < T; ++t) {
      VkMemoryType& real = m->memoryTypes[t];
      VkMemoryType copy = real;
      copy.propertyFlags &= ~VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
      if ((real.propertyFlags & VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT) && (real.propertyFlags & host)) {
        real.propertyFlags &= ~host;
        m->memoryTypes[T + t] = copy;
      } else {
        m->memoryTypes[T + t] = VkMemoryType{0, real.heapIndex};  // a copy without properties
      }
    }
    m->memoryTypeCount = 2 * T;
  }
  static VKAPI_ATTR void VKAPI_CALL buffer_requirements(VkDevice d, VkBuffer b, VkMemoryRequirements* r) {
    vkGetBufferMemoryRequirements(d, b, r);
    if (state().discrete) r->memoryTypeBits |= r->memoryTypeBits << real_types();
  }
  static VKAPI_ATTR VkResult VKAPI_CALL allocate_memory(VkDevice d, const VkMemoryAllocateInfo* info,
                                                        const VkAllocationCallbacks* a, VkDeviceMemory* m) {
    VkMemoryAllocateInfo real = *info;
    if (state().discrete) real.memoryTypeIndex %= real_types();
    return vkAllocateMemory(d, &real, a, m);
  }
  static uint32_t real_types() { return state().real_types; }

  static PFN_vkVoidFunction wrapped(const char* name) {
    if (!std::strcmp(name, "vkGetDeviceProcAddr")) return PFN_vkVoidFunction(&get_device_proc_addr);
    if (!std::strcmp(name, "vkQueueSubmit")) return PFN_vkVoidFunction(&queue_submit);
    if (!std::strcmp(name, "vkWaitForFences")) return PFN_vkVoidFunction(&wait_for_fences);
    if (!std::strcmp(name, "vkGetFenceStatus")) return PFN_vkVoidFunction(&get_fence_status);
    if (!std::strcmp(name, "vkGetPhysicalDeviceMemoryProperties")) return PFN_vkVoidFunction(&memory_properties);
    if (!std::strcmp(name, "vkGetBufferMemoryRequirements")) return PFN_vkVoidFunction(&buffer_requirements);
    if (!std::strcmp(name, "vkAllocateMemory")) return PFN_vkVoidFunction(&allocate_memory);
    return nullptr;
  }
  static VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL get_instance_proc_addr(VkInstance instance, const char* name) {
    if (PFN_vkVoidFunction f = wrapped(name)) return f;
    return vkGetInstanceProcAddr(instance, name);
  }
  static VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL get_device_proc_addr(VkDevice device, const char* name) {
    if (PFN_vkVoidFunction f = wrapped(name)) return f;
    return vkGetDeviceProcAddr(device, name);
  }
};

}  // namespace facesculpt::testing
