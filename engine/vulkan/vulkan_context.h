// A thin layer over the Vulkan C API (vk-bootstrap style: builders return Result<T>): the
// instance, the device and its one compute queue, buffers, and the validation messages. The
// context either owns everything (create) or borrows a host application's objects (adopt).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "result.h"
#include "vulkan/vulkan_api.h"
#include "vulkan/vulkan_dispatch.h"

namespace facesculpt {

// "VK_ERROR_OUT_OF_DEVICE_MEMORY" and so on.
const char* vk_result_name(VkResult r);
// fail("what: VK_ERROR_...") for a failed call.
Error vk_fail(const std::string& what, VkResult r);

struct ContextOptions {
  bool validation = false;  // VK_LAYER_KHRONOS_validation, its warnings and errors counted
  // Which device: "" picks the best (discrete > integrated > virtual > CPU); a number is an
  // index into vkEnumeratePhysicalDevices; anything else a substring of the device name.
  // Empty falls back to $FACESCULPT_DEVICE.
  std::string device;
  // Extensions a window system needs (glfwGetRequiredInstanceExtensions; VK_KHR_swapchain).
  std::vector<std::string> instance_extensions, device_extensions;
  // Where the context's Vulkan functions come from (vulkan_dispatch.h); null: the loader's.
  PFN_vkGetInstanceProcAddr get_instance_proc_addr = nullptr;
};

// Where a buffer's memory lives. kDevice: device-local (fast for kernels, no host access).
// kUpload: host-visible and coherent, device-local where the device offers it (the small
// per-solve data). kReadback: host-visible, cached where offered (what the host reads).
enum class MemoryUse { kDevice, kUpload, kReadback };

class VulkanContext;

// Bytes the host has written into and read from device memory, through Buffer::write and
// Buffer::read: the one path there is to a buffer's memory, so what a solve moves is
// measured where it happens (docs/design.md#vulkan).
struct HostTraffic {
  uint64_t h2d_bytes = 0, d2h_bytes = 0;
};

// A buffer and its memory; move-only, released with the context's device.
class Buffer {
 public:
  Buffer() = default;
  Buffer(Buffer&& o) noexcept { *this = std::move(o); }
  Buffer& operator=(Buffer&& o) noexcept;
  ~Buffer() { reset(); }
  void reset();
  VkBuffer handle() const { return buffer_; }
  VkDeviceSize size() const { return size_; }
  bool host_visible() const { return mapped_ != nullptr; }
  // Host access to a host-visible buffer, counted on its context's host_traffic(). Fails on
  // a buffer that is not host-visible and on a range outside it.
  Status write(VkDeviceSize offset, const void* data, VkDeviceSize bytes);
  Status read(VkDeviceSize offset, void* data, VkDeviceSize bytes) const;

 private:
  friend class VulkanContext;
  struct Counters;
  Status check_range(const char* what, VkDeviceSize offset, VkDeviceSize bytes) const;
  Counters* counters_ = nullptr;        // the context's
  const VulkanDispatch* vk_ = nullptr;  // the context's
  VkDevice device_ = VK_NULL_HANDLE;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkDeviceSize size_ = 0;
  void* mapped_ = nullptr;
};

// A texel-buffer view of a whole Buffer (VK_FORMAT_R32_*, one texel per 4 to 16 bytes); move-only.
// Kernels read through it where a storage-buffer load would cost more (compute/README.md).
class BufferView {
 public:
  BufferView() = default;
  BufferView(BufferView&& o) noexcept { *this = std::move(o); }
  BufferView& operator=(BufferView&& o) noexcept;
  ~BufferView() { reset(); }
  void reset();
  VkBufferView handle() const { return view_; }

 private:
  friend class VulkanContext;
  const VulkanDispatch* vk_ = nullptr;  // the context's
  VkDevice device_ = VK_NULL_HANDLE;
  VkBufferView view_ = VK_NULL_HANDLE;
};

class VulkanContext {
 public:
  // Creates an instance (with validation on request), picks a physical device with a compute
  // queue and creates a logical device with one queue.
  static Result<std::unique_ptr<VulkanContext>> create(const ContextOptions& options);

  // Borrows a host application's objects (a game engine's): nothing adopted is destroyed by
  // the context. The queue must belong to `queue_family` and support compute.
  struct External {
    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice physical_device = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    uint32_t queue_family = 0;
    VkQueue queue = VK_NULL_HANDLE;
    // The host's loader entry point: the context calls every Vulkan function through what it
    // gives (vulkan_dispatch.h). Null: the loader this build reaches (loader_proc_addr); the
    // shared C library requires it.
    PFN_vkGetInstanceProcAddr get_instance_proc_addr = nullptr;
  };
  static Result<std::unique_ptr<VulkanContext>> adopt(const External& external);

  ~VulkanContext();
  VulkanContext(const VulkanContext&) = delete;
  VulkanContext& operator=(const VulkanContext&) = delete;

  // This context's Vulkan functions: every call on its objects goes through them.
  const VulkanDispatch& vk() const { return vk_; }
  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physical_device() const { return physical_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  uint32_t queue_family() const { return queue_family_; }
  const VkPhysicalDeviceProperties& properties() const { return properties_; }
  std::string device_name() const { return properties_.deviceName; }
  bool owns_device() const { return owns_; }
  bool validation_enabled() const { return messenger_ != VK_NULL_HANDLE; }

  // Warnings and errors the validation layer reported so far (0 when validation is off).
  int validation_messages() const { return messages_->count.load(); }
  std::string last_validation_message() const;

  // A buffer of `size` bytes; host-visible ones stay mapped for their lifetime.
  Result<Buffer> create_buffer(VkDeviceSize size, VkBufferUsageFlags usage, MemoryUse use);
  uint64_t buffers_created() const { return buffers_created_; }
  // A view of all of `buffer` as texels of `format` (a 32-bit-per-component format), for a
  // uniform texel buffer or, with `storage`, a storage texel buffer. Fails, naming the limit,
  // where the device does not support the format so or the buffer holds more texels than
  // maxTexelBufferElements.
  Result<BufferView> create_buffer_view(const Buffer& buffer, VkFormat format, bool storage);
  // What the host has written into and read from this context's buffers so far.
  HostTraffic host_traffic() const;
  // A memory type allowed by `type_bits` with all of `want`, or -1.
  int find_memory_type(uint32_t type_bits, VkMemoryPropertyFlags want) const;

 private:
  VulkanContext() = default;
  Status create_instance(const ContextOptions& options);  // and the validation messenger
  Status pick_physical_device(const std::string& want);
  Status create_device(const ContextOptions& options);
  Status init_device_properties();

  struct Messages {
    std::atomic<int> count{0};
    std::mutex mutex;
    std::string last;
  };
  static VKAPI_ATTR VkBool32 VKAPI_CALL on_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                   VkDebugUtilsMessageTypeFlagsEXT type,
                                                   const VkDebugUtilsMessengerCallbackDataEXT* data, void* user);

  VulkanDispatch vk_;
  bool owns_ = false;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  VkPhysicalDeviceProperties properties_{};
  VkPhysicalDeviceMemoryProperties memory_{};
  std::unique_ptr<Messages> messages_ = std::make_unique<Messages>();
  std::unique_ptr<Buffer::Counters> counters_;
  uint64_t buffers_created_ = 0;
};

}  // namespace facesculpt
