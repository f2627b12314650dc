// The Vulkan API as this build reaches it. The static libraries call the loader they link
// (libvulkan); the shared C library (libfacesculpt.so, docs/embedding.md) is compiled with
// FACESCULPT_VOLK and reaches every entry point through volk's table, loaded from the host's
// vkGetInstanceProcAddr (VulkanContext::adopt) or the system loader found at run time
// (VulkanContext::create), so it links no loader of its own.
#pragma once

#ifdef FACESCULPT_VOLK
#include <volk.h>
#else
#include <vulkan/vulkan.h>
#endif
