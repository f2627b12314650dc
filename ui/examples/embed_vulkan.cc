// A host application (a game engine, say) that owns its Vulkan instance, device and queue and
// embeds the facesculpt solver on them: it solves a nose drag, then copies the blended face
// out of the solver's vertex buffer with its own command buffer on its own queue, as a renderer
// would bind it, and checks the copy against the solver's own read-back. See docs/embedding.md.
//
//   embed_vulkan MODEL      exit 0 when the copy matches and the validation layer was silent
#include <vulkan/vulkan.h>

#include <cstdio>
#include <cstring>
#include <vector>

#include "bench/scenarios.h"
#include "model/model_io.h"
#include "vulkan_solver.h"

namespace {

int messages = 0;  // the example's own debug messenger count (the host owns the instance)

VKAPI_ATTR VkBool32 VKAPI_CALL on_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                          VkDebugUtilsMessageTypeFlagsEXT,
                                          const VkDebugUtilsMessengerCallbackDataEXT* d, void*) {
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    ++messages;
    std::fprintf(stderr, "validation: %s\n", d->pMessage);
  }
  return VK_FALSE;
}

int die(const char* what) {
  std::fprintf(stderr, "embed_vulkan: %s\n", what);
  return 1;
}

// A host checks every call; here a failure ends the example.
bool failed(VkResult r, const char* what) {
  if (r == VK_SUCCESS || r == VK_INCOMPLETE) return false;
  std::fprintf(stderr, "embed_vulkan: %s failed (VkResult %d)\n", what, int(r));
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace facesculpt;
  if (argc != 2) return std::fprintf(stderr, "usage: embed_vulkan MODEL\n"), 2;
  auto model = load_model(argv[1]);
  if (!model) return die(model.error().c_str());

  // --- The host's own Vulkan objects -------------------------------------------------------
  const char* layer = "VK_LAYER_KHRONOS_validation";
  const char* ext = VK_EXT_DEBUG_UTILS_EXTENSION_NAME;
  VkDebugUtilsMessengerCreateInfoEXT dbg{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  dbg.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  dbg.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT;
  dbg.pfnUserCallback = on_message;
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "embed_vulkan";
  app.apiVersion = VK_API_VERSION_1_2;
  VkInstanceCreateInfo ici{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ici.pNext = &dbg;
  ici.pApplicationInfo = &app;
  ici.enabledLayerCount = 1;
  ici.ppEnabledLayerNames = &layer;
  ici.enabledExtensionCount = 1;
  ici.ppEnabledExtensionNames = &ext;
  VkInstance instance;
  if (vkCreateInstance(&ici, nullptr, &instance) != VK_SUCCESS) return die("vkCreateInstance (validation layer?)");
  auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
      vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
  VkDebugUtilsMessengerEXT messenger;
  if (!create_messenger ||
      failed(create_messenger(instance, &dbg, nullptr, &messenger), "vkCreateDebugUtilsMessengerEXT"))
    return 1;
  uint32_t n = 1;
  VkPhysicalDevice physical;
  if (failed(vkEnumeratePhysicalDevices(instance, &n, &physical), "vkEnumeratePhysicalDevices"))
    return 1;  // the first is enough
  if (n == 0) return die("no Vulkan device");
  uint32_t families = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &families, nullptr);
  std::vector<VkQueueFamilyProperties> fp(families);
  vkGetPhysicalDeviceQueueFamilyProperties(physical, &families, fp.data());
  uint32_t family = 0;
  while (family < families &&
         !(fp[family].queueFlags & VK_QUEUE_GRAPHICS_BIT && fp[family].queueFlags & VK_QUEUE_COMPUTE_BIT))
    ++family;
  if (family == families) return die("no graphics+compute queue family");
  const float priority = 1;
  VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qci.queueFamilyIndex = family;
  qci.queueCount = 1;
  qci.pQueuePriorities = &priority;
  VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  dci.queueCreateInfoCount = 1;
  dci.pQueueCreateInfos = &qci;
  VkDevice device;
  if (vkCreateDevice(physical, &dci, nullptr, &device) != VK_SUCCESS) return die("vkCreateDevice");
  VkQueue queue;
  vkGetDeviceQueue(device, family, 0, &queue);

  int status = 0;
  {
    // --- facesculpt on the host's device ----------------------------------------------------
    auto context = VulkanContext::adopt({instance, physical, device, family, queue});
    if (!context) return die(context.error().c_str());
    auto solver = VulkanSolver::create(context->get(), *model);
    if (!solver) return die(solver.error().c_str());
    auto scenario = make_scenario(*model, "direct");
    if (!scenario) return die(scenario.error().c_str());
    auto report = (*solver)->solve_resident(scenario->bones, scenario->constraints, SolveOptions());
    if (!report) return die(report.error().c_str());

    // --- The host reads the face buffer as its renderer would -------------------------------
    const VkDeviceSize bytes = (*solver)->face_buffer_size();
    VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bci.size = bytes;
    bci.usage = VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    VkBuffer copy;
    if (failed(vkCreateBuffer(device, &bci, nullptr, &copy), "vkCreateBuffer")) return 1;
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(device, copy, &req);
    VkPhysicalDeviceMemoryProperties mp;
    vkGetPhysicalDeviceMemoryProperties(physical, &mp);
    uint32_t type = 0;
    const VkMemoryPropertyFlags host = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
    while (type < mp.memoryTypeCount &&
           !((req.memoryTypeBits >> type & 1) && (mp.memoryTypes[type].propertyFlags & host) == host))
      ++type;
    VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    mai.allocationSize = req.size;
    mai.memoryTypeIndex = type;
    VkDeviceMemory memory;
    if (failed(vkAllocateMemory(device, &mai, nullptr, &memory), "vkAllocateMemory")) return 1;
    if (failed(vkBindBufferMemory(device, copy, memory, 0), "vkBindBufferMemory")) return 1;
    VkCommandPoolCreateInfo pci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pci.queueFamilyIndex = family;
    VkCommandPool pool;
    if (failed(vkCreateCommandPool(device, &pci, nullptr, &pool), "vkCreateCommandPool")) return 1;
    VkCommandBufferAllocateInfo cai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    cai.commandPool = pool;
    cai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    cai.commandBufferCount = 1;
    VkCommandBuffer cmd;
    if (failed(vkAllocateCommandBuffers(device, &cai, &cmd), "vkAllocateCommandBuffers")) return 1;
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    if (failed(vkBeginCommandBuffer(cmd, &bi), "vkBeginCommandBuffer")) return 1;
    // The barrier docs/embedding.md asks for: the solver's compute writes before this use. A
    // renderer would name VERTEX_INPUT / VERTEX_ATTRIBUTE_READ instead of TRANSFER.
    VkBufferMemoryBarrier barrier{VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER};
    barrier.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    barrier.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
    barrier.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    barrier.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    barrier.buffer = (*solver)->face_buffer();
    barrier.size = VK_WHOLE_SIZE;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 1,
                         &barrier, 0, nullptr);
    VkBufferCopy region{0, 0, bytes};
    vkCmdCopyBuffer(cmd, (*solver)->face_buffer(), copy, 1, &region);
    VkMemoryBarrier to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0,
                         nullptr);
    if (failed(vkEndCommandBuffer(cmd), "vkEndCommandBuffer")) return 1;
    VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cmd;
    if (failed(vkQueueSubmit(queue, 1, &si, VK_NULL_HANDLE), "vkQueueSubmit") ||
        failed(vkQueueWaitIdle(queue), "vkQueueWaitIdle"))
      return 1;
    std::vector<float> mine(bytes / 4);
    void* p;
    if (failed(vkMapMemory(device, memory, 0, bytes, 0, &p), "vkMapMemory")) return 1;
    std::memcpy(mine.data(), p, bytes);
    vkUnmapMemory(device, memory);

    auto theirs = (*solver)->read_face();
    if (!theirs) return die(theirs.error().c_str());
    double worst = 0;
    for (size_t v = 0; v < theirs->size(); ++v)
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(double(mine[8 * v + c]) - (*theirs)[v][c]));
    const int nose = model->landmarks.count("nose_tip") ? model->landmarks.at("nose_tip") : 0;
    std::printf(
        "embed_vulkan: %s: solved in %d Gauss-Newton iterations (E %.6g -> %.6g), nose tip z %.3f -> %.3f mm;"
        " host copy of the face buffer vs read-back: max difference %.3g mm\n",
        (*solver)->device_name().c_str(), report->gn_iterations, report->initial_energy, report->final_energy,
        model->mean_face[nose].z(), mine[8 * nose + 2], worst);
    if (worst != 0 || report->final_energy >= report->initial_energy) status = 1;
    vkDestroyCommandPool(device, pool, nullptr);
    vkDestroyBuffer(device, copy, nullptr);
    vkFreeMemory(device, memory, nullptr);
  }  // the solver and the adopted context go first; the host's objects are the host's to destroy
  vkDestroyDevice(device, nullptr);
  auto destroy_messenger = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
      vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
  destroy_messenger(instance, messenger, nullptr);
  vkDestroyInstance(instance, nullptr);
  if (messages) std::fprintf(stderr, "embed_vulkan: %d validation messages\n", messages);
  return status || messages ? 1 : 0;
}
