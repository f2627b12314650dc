#include "vulkan/vulkan_context.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace facesculpt {

// The X-macro list as written: clang-format lays it out differently on each run.
// clang-format off
const char* vk_result_name(VkResult r) {
  switch (r) {
#define NAME(x) \
  case x: return #x;
    NAME(VK_SUCCESS) NAME(VK_NOT_READY) NAME(VK_TIMEOUT) NAME(VK_INCOMPLETE)
    NAME(VK_ERROR_OUT_OF_HOST_MEMORY) NAME(VK_ERROR_OUT_OF_DEVICE_MEMORY) NAME(VK_ERROR_INITIALIZATION_FAILED)
    NAME(VK_ERROR_DEVICE_LOST) NAME(VK_ERROR_MEMORY_MAP_FAILED) NAME(VK_ERROR_LAYER_NOT_PRESENT)
    NAME(VK_ERROR_EXTENSION_NOT_PRESENT) NAME(VK_ERROR_FEATURE_NOT_PRESENT) NAME(VK_ERROR_INCOMPATIBLE_DRIVER)
    NAME(VK_ERROR_TOO_MANY_OBJECTS) NAME(VK_ERROR_FORMAT_NOT_SUPPORTED) NAME(VK_ERROR_UNKNOWN)
#undef NAME
    default: return "VkResult(unknown)";
  }
}
// clang-format on

Error vk_fail(const std::string& what, VkResult r) {
  // A lost device or exhausted memory says nothing about the request: the caller may run it
  // elsewhere (the editor goes on on the CPU reference).
  const bool device =
      r == VK_ERROR_DEVICE_LOST || r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY;
  return Error{what + ": " + vk_result_name(r), device ? ErrorKind::kDevice : ErrorKind::kRequest};
}

struct Buffer::Counters {
  std::atomic<uint64_t> h2d{0}, d2h{0};
};

Buffer& Buffer::operator=(Buffer&& o) noexcept {
  if (this != &o) {
    reset();
    std::swap(counters_, o.counters_);
    std::swap(vk_, o.vk_);
    std::swap(device_, o.device_);
    std::swap(buffer_, o.buffer_);
    std::swap(memory_, o.memory_);
    std::swap(size_, o.size_);
    std::swap(mapped_, o.mapped_);
  }
  return *this;
}

void Buffer::reset() {
  if (device_ == VK_NULL_HANDLE) return;
  if (buffer_) vk_->DestroyBuffer(device_, buffer_, nullptr);
  if (memory_) vk_->FreeMemory(device_, memory_, nullptr);  // unmaps too
  device_ = VK_NULL_HANDLE;
  buffer_ = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
  size_ = 0;
  mapped_ = nullptr;
  counters_ = nullptr;
}

BufferView& BufferView::operator=(BufferView&& o) noexcept {
  if (this != &o) {
    reset();
    std::swap(vk_, o.vk_);
    std::swap(device_, o.device_);
    std::swap(view_, o.view_);
  }
  return *this;
}

void BufferView::reset() {
  if (view_) vk_->DestroyBufferView(device_, view_, nullptr);
  device_ = VK_NULL_HANDLE;
  view_ = VK_NULL_HANDLE;
}

Status Buffer::check_range(const char* what, VkDeviceSize offset, VkDeviceSize bytes) const {
  if (!mapped_) return fail(std::string("vulkan: ") + what + " of a buffer that is not host-visible");
  if (offset > size_ || bytes > size_ - offset)
    return fail(std::string("vulkan: ") + what + " of " + std::to_string(bytes) + " bytes at " +
                std::to_string(offset) + " outside a buffer of " + std::to_string(size_));
  return Ok{};
}

Status Buffer::write(VkDeviceSize offset, const void* data, VkDeviceSize bytes) {
  if (auto st = check_range("write", offset, bytes); !st) return st;
  std::memcpy(static_cast<char*>(mapped_) + offset, data, bytes);
  counters_->h2d += bytes;
  return Ok{};
}

Status Buffer::read(VkDeviceSize offset, void* data, VkDeviceSize bytes) const {
  if (auto st = check_range("read", offset, bytes); !st) return st;
  std::memcpy(data, static_cast<const char*>(mapped_) + offset, bytes);
  counters_->d2h += bytes;
  return Ok{};
}

VKAPI_ATTR VkBool32 VKAPI_CALL VulkanContext::on_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                         VkDebugUtilsMessageTypeFlagsEXT,
                                                         const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  if (severity < VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) return VK_FALSE;
  auto* m = static_cast<Messages*>(user);
  m->count.fetch_add(1);
  std::lock_guard<std::mutex> lock(m->mutex);
  m->last = data && data->pMessage ? data->pMessage : "(no message)";
  std::fprintf(stderr, "vulkan validation: %s\n", m->last.c_str());
  return VK_FALSE;
}

std::string VulkanContext::last_validation_message() const {
  std::lock_guard<std::mutex> lock(messages_->mutex);
  return messages_->last;
}

namespace {

// What the solver's kernels need: Vulkan 1.1 subgroup arithmetic in compute shaders, and the
// descriptors of their one set.
std::string unsuitable(const VulkanDispatch& vk, VkPhysicalDevice pd) {
  VkPhysicalDeviceProperties p;
  vk.GetPhysicalDeviceProperties(pd, &p);
  if (p.apiVersion < VK_API_VERSION_1_1) return "Vulkan 1.1 is required";
  VkPhysicalDeviceSubgroupProperties sg{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  p2.pNext = &sg;
  vk.GetPhysicalDeviceProperties2(pd, &p2);
  if (!(sg.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) ||
      !(sg.supportedOperations & VK_SUBGROUP_FEATURE_ARITHMETIC_BIT) || sg.subgroupSize < 4)
    return "subgroup arithmetic in compute shaders (subgroup size >= 4) is required";
  if (p.limits.maxPerStageDescriptorStorageBuffers < 32) return "32 storage buffers per stage are required";
  // The texel-buffer views (Vulkan guarantees 16 and 4; desktop GPUs and lavapipe have far more).
  if (p.limits.maxPerStageDescriptorSampledImages < 18) return "18 uniform texel buffers per stage are required";
  if (p.limits.maxPerStageDescriptorStorageImages < 4) return "4 storage texel buffers per stage are required";
  return "";
}

int compute_family(const VulkanDispatch& vk, VkPhysicalDevice pd) {
  uint32_t n = 0;
  vk.GetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
  std::vector<VkQueueFamilyProperties> f(n);
  vk.GetPhysicalDeviceQueueFamilyProperties(pd, &n, f.data());
  // A family with graphics too, so that a renderer can share the queue and the buffers.
  for (uint32_t i = 0; i < n; ++i)
    if ((f[i].queueFlags & VK_QUEUE_COMPUTE_BIT) && (f[i].queueFlags & VK_QUEUE_GRAPHICS_BIT)) return int(i);
  for (uint32_t i = 0; i < n; ++i)
    if (f[i].queueFlags & VK_QUEUE_COMPUTE_BIT) return int(i);
  return -1;
}

int type_rank(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
    default: return 0;
  }
}

bool has_layer(const VulkanDispatch& vk, const char* name) {
  uint32_t n = 0;
  if (vk.EnumerateInstanceLayerProperties(&n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkLayerProperties> layers(n);
  if (VkResult r = vk.EnumerateInstanceLayerProperties(&n, layers.data()); r != VK_SUCCESS && r != VK_INCOMPLETE)
    return false;
  layers.resize(n);
  for (const auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

}  // namespace

Status VulkanContext::init_device_properties() {
  vk_.GetPhysicalDeviceProperties(physical_, &properties_);
  vk_.GetPhysicalDeviceMemoryProperties(physical_, &memory_);
  if (std::string why = unsuitable(vk_, physical_); !why.empty())
    return fail(std::string("vulkan: device '") + properties_.deviceName + "' is unsuitable: " + why);
  return Ok{};
}

Status VulkanContext::create_instance(const ContextOptions& options) {
  if (auto st = vk_.load_global(options.get_instance_proc_addr); !st) return st;
  const char* kValidation = "VK_LAYER_KHRONOS_validation";
  if (options.validation && !has_layer(vk_, kValidation))
    return fail(
        "vulkan: validation requested but VK_LAYER_KHRONOS_validation is not installed (vulkan-validationlayers)");
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "facesculpt";
  app.apiVersion = VK_API_VERSION_1_2;
  std::vector<const char*> layers, extensions;
  VkDebugUtilsMessengerCreateInfoEXT dbg{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  dbg.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  dbg.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                    VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  dbg.pfnUserCallback = &VulkanContext::on_message;
  dbg.pUserData = messages_.get();
  VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ici.pApplicationInfo = &app;
  // With validation, the synchronization checks too: hazards between the kernels, the
  // transfers and the host's reads are what a race on a real GPU would be.
  const VkValidationFeatureEnableEXT enables[] = {VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
  VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  features.enabledValidationFeatureCount = 1;
  features.pEnabledValidationFeatures = enables;
  if (options.validation) {
    layers.push_back(kValidation);
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    features.pNext = &dbg;  // the messenger also covers instance creation and destruction
    ici.pNext = &features;
  }
  for (const std::string& e : options.instance_extensions) extensions.push_back(e.c_str());
  ici.enabledLayerCount = static_cast<uint32_t>(layers.size());
  ici.ppEnabledLayerNames = layers.data();
  ici.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  ici.ppEnabledExtensionNames = extensions.data();
  if (VkResult r = vk_.CreateInstance(&ici, nullptr, &instance_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkCreateInstance (is a Vulkan driver installed? mesa-vulkan-drivers gives lavapipe)", r);
  if (auto st = vk_.load_instance(instance_, options.validation); !st) return st;
  if (!options.validation) return Ok{};
  if (VkResult r = vk_.CreateDebugUtilsMessengerEXT(instance_, &dbg, nullptr, &messenger_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkCreateDebugUtilsMessengerEXT", r);
  return Ok{};
}

// The best suitable device matching `want` (see ContextOptions::device), or why none is.
Status VulkanContext::pick_physical_device(const std::string& want) {
  uint32_t n = 0;
  if (VkResult r = vk_.EnumeratePhysicalDevices(instance_, &n, nullptr); r != VK_SUCCESS)
    return vk_fail("vulkan: vkEnumeratePhysicalDevices", r);
  std::vector<VkPhysicalDevice> devices(n);
  if (VkResult r = vk_.EnumeratePhysicalDevices(instance_, &n, devices.data()); r != VK_SUCCESS && r != VK_INCOMPLETE)
    return vk_fail("vulkan: vkEnumeratePhysicalDevices", r);
  if (devices.empty()) return fail("vulkan: no physical device (install mesa-vulkan-drivers for lavapipe)");
  int best = -1, best_rank = -1;
  std::string names, rejected;
  const bool numeric = !want.empty() && want.find_first_not_of("0123456789") == std::string::npos;
  for (uint32_t i = 0; i < n; ++i) {
    VkPhysicalDeviceProperties p;
    vk_.GetPhysicalDeviceProperties(devices[i], &p);
    names += (names.empty() ? "" : ", ") + std::to_string(i) + " '" + p.deviceName + "'";
    if (numeric && std::stoul(want) != i) continue;
    if (!want.empty() && !numeric && std::string(p.deviceName).find(want) == std::string::npos) continue;
    if (std::string why = unsuitable(vk_, devices[i]); !why.empty() || compute_family(vk_, devices[i]) < 0) {
      rejected += std::string(" '") + p.deviceName + "': " + (why.empty() ? "no compute queue" : why) + ";";
      continue;
    }
    if (type_rank(p.deviceType) > best_rank) best = int(i), best_rank = type_rank(p.deviceType);
  }
  if (best < 0)
    return fail("vulkan: no suitable device" + (want.empty() ? std::string() : " matching '" + want + "'") +
                " (devices: " + names + ")" + (rejected.empty() ? "" : "; rejected:" + rejected));
  physical_ = devices[best];
  queue_family_ = static_cast<uint32_t>(compute_family(vk_, physical_));
  return init_device_properties();
}

Status VulkanContext::create_device(const ContextOptions& options) {
  const float priority = 1;
  VkDeviceQueueCreateInfo q{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  q.queueFamilyIndex = queue_family_;
  q.queueCount = 1;
  q.pQueuePriorities = &priority;
  VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  dci.queueCreateInfoCount = 1;
  dci.pQueueCreateInfos = &q;
  std::vector<const char*> device_extensions;
  for (const std::string& e : options.device_extensions) device_extensions.push_back(e.c_str());
  dci.enabledExtensionCount = static_cast<uint32_t>(device_extensions.size());
  dci.ppEnabledExtensionNames = device_extensions.data();
  if (VkResult r = vk_.CreateDevice(physical_, &dci, nullptr, &device_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkCreateDevice", r);
  if (auto st = vk_.load_device(device_); !st) return st;
  vk_.GetDeviceQueue(device_, queue_family_, 0, &queue_);
  return Ok{};
}

Result<std::unique_ptr<VulkanContext>> VulkanContext::create(const ContextOptions& options) {
  std::unique_ptr<VulkanContext> c(new VulkanContext());
  c->owns_ = true;
  if (auto st = c->create_instance(options); !st) return st;
  std::string want = options.device;
  if (want.empty())
    if (const char* env = std::getenv("FACESCULPT_DEVICE")) want = env;
  if (auto st = c->pick_physical_device(want); !st) return st;
  if (auto st = c->create_device(options); !st) return st;
  return c;
}

Result<std::unique_ptr<VulkanContext>> VulkanContext::adopt(const External& e) {
  if (!e.instance || !e.physical_device || !e.device || !e.queue)
    return fail("vulkan: adopt needs an instance, a physical device, a device and a queue");
#ifdef FACESCULPT_VOLK
  if (!e.get_instance_proc_addr) return fail("vulkan: adopt needs the host's vkGetInstanceProcAddr");
#endif
  std::unique_ptr<VulkanContext> c(new VulkanContext());
  VulkanDispatch& vk = c->vk_;
  if (auto st = vk.load_global(e.get_instance_proc_addr); !st) return st;
  if (auto st = vk.load_instance(e.instance, false); !st) return st;
  if (auto st = vk.load_device(e.device); !st) return st;
  c->owns_ = false;
  c->instance_ = e.instance;
  c->physical_ = e.physical_device;
  c->device_ = e.device;
  c->queue_ = e.queue;
  c->queue_family_ = e.queue_family;
  uint32_t n = 0;
  vk.GetPhysicalDeviceQueueFamilyProperties(c->physical_, &n, nullptr);
  std::vector<VkQueueFamilyProperties> f(n);
  vk.GetPhysicalDeviceQueueFamilyProperties(c->physical_, &n, f.data());
  if (e.queue_family >= n || !(f[e.queue_family].queueFlags & VK_QUEUE_COMPUTE_BIT))
    return fail("vulkan: adopted queue family " + std::to_string(e.queue_family) + " does not support compute");
  if (auto st = c->init_device_properties(); !st) return st;
  return c;
}

VulkanContext::~VulkanContext() {
  if (!owns_) return;
  if (device_) {
    vk_.DeviceWaitIdle(device_);
    vk_.DestroyDevice(device_, nullptr);
  }
  if (messenger_) vk_.DestroyDebugUtilsMessengerEXT(instance_, messenger_, nullptr);
  if (instance_) vk_.DestroyInstance(instance_, nullptr);
}

int VulkanContext::find_memory_type(uint32_t type_bits, VkMemoryPropertyFlags want) const {
  for (uint32_t i = 0; i < memory_.memoryTypeCount; ++i)
    if ((type_bits & (1u << i)) && (memory_.memoryTypes[i].propertyFlags & want) == want) return int(i);
  return -1;
}

HostTraffic VulkanContext::host_traffic() const {
  if (!counters_) return {};
  return {counters_->h2d.load(), counters_->d2h.load()};
}

Result<Buffer> VulkanContext::create_buffer(VkDeviceSize size, VkBufferUsageFlags usage, MemoryUse use) {
  Buffer b;
  if (!counters_) counters_ = std::make_unique<Buffer::Counters>();
  b.counters_ = counters_.get();
  b.vk_ = &vk_;
  b.device_ = device_;
  b.size_ = std::max<VkDeviceSize>(size, 16);  // zero-sized buffers are invalid; empty arrays still bind
  VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
  bci.size = b.size_;
  bci.usage = usage;
  bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  if (VkResult r = vk_.CreateBuffer(device_, &bci, nullptr, &b.buffer_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkCreateBuffer of " + std::to_string(size) + " bytes", r);
  VkMemoryRequirements req;
  vk_.GetBufferMemoryRequirements(device_, b.buffer_, &req);
  const VkMemoryPropertyFlags host = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  // Preferred properties first, then the acceptable ones.
  std::vector<VkMemoryPropertyFlags> wants;
  switch (use) {
    case MemoryUse::kDevice: wants = {VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0}; break;
    case MemoryUse::kUpload: wants = {host | VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, host}; break;
    case MemoryUse::kReadback: wants = {host | VK_MEMORY_PROPERTY_HOST_CACHED_BIT, host}; break;
  }
  int type = -1;
  for (VkMemoryPropertyFlags want : wants) {
    for (uint32_t i = 0; i < memory_.memoryTypeCount && type < 0; ++i)
      if ((req.memoryTypeBits & (1u << i)) && (memory_.memoryTypes[i].propertyFlags & want) == want) type = int(i);
    if (type >= 0) break;
  }
  if (type < 0) return fail("vulkan: no memory type for a buffer of " + std::to_string(size) + " bytes");
  VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  mai.allocationSize = req.size;
  mai.memoryTypeIndex = static_cast<uint32_t>(type);
  if (VkResult r = vk_.AllocateMemory(device_, &mai, nullptr, &b.memory_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkAllocateMemory of " + std::to_string(req.size) + " bytes", r);
  if (VkResult r = vk_.BindBufferMemory(device_, b.buffer_, b.memory_, 0); r != VK_SUCCESS)
    return vk_fail("vulkan: vkBindBufferMemory", r);
  if (memory_.memoryTypes[type].propertyFlags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT)
    if (VkResult r = vk_.MapMemory(device_, b.memory_, 0, VK_WHOLE_SIZE, 0, &b.mapped_); r != VK_SUCCESS)
      return vk_fail("vulkan: vkMapMemory", r);
  ++buffers_created_;
  return b;
}

namespace {

// Bytes per texel of the 32-bit-component formats the views use; 0 for any other.
VkDeviceSize texel_bytes(VkFormat format) {
  switch (format) {
    case VK_FORMAT_R32_SFLOAT:
    case VK_FORMAT_R32_UINT: return 4;
    case VK_FORMAT_R32G32_SFLOAT:
    case VK_FORMAT_R32G32_UINT: return 8;
    case VK_FORMAT_R32G32B32A32_SFLOAT:
    case VK_FORMAT_R32G32B32A32_UINT: return 16;
    default: return 0;
  }
}

}  // namespace

Result<BufferView> VulkanContext::create_buffer_view(const Buffer& buffer, VkFormat format, bool storage) {
  const VkDeviceSize bytes = texel_bytes(format);
  if (bytes == 0) return fail("vulkan: a buffer view of an unsupported format (" + std::to_string(format) + ")");
  VkFormatProperties fp;
  vk_.GetPhysicalDeviceFormatProperties(physical_, format, &fp);
  const VkFormatFeatureFlags need =
      storage ? VK_FORMAT_FEATURE_STORAGE_TEXEL_BUFFER_BIT : VK_FORMAT_FEATURE_UNIFORM_TEXEL_BUFFER_BIT;
  if (!(fp.bufferFeatures & need))
    return fail(std::string("vulkan: this device cannot read format ") + std::to_string(format) + " as a " +
                (storage ? "storage" : "uniform") + " texel buffer");
  const VkDeviceSize texels = buffer.size() / bytes;
  if (texels > properties_.limits.maxTexelBufferElements)
    return fail("vulkan: a texel buffer of " + std::to_string(texels) + " texels; this device allows at most " +
                std::to_string(properties_.limits.maxTexelBufferElements) + " (maxTexelBufferElements)");
  VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
  vi.buffer = buffer.handle();
  vi.format = format;
  vi.range = texels * bytes;
  BufferView v;
  v.vk_ = &vk_;
  v.device_ = device_;
  if (VkResult r = vk_.CreateBufferView(device_, &vi, nullptr, &v.view_); r != VK_SUCCESS)
    return vk_fail("vulkan: vkCreateBufferView", r);
  return v;
}

}  // namespace facesculpt
