// The Vulkan API's types as this build sees them. Calls go through each context's own table
// (vulkan_dispatch.h), never through these headers' global functions. The shared C library
// (libfacesculpt.so, docs/embedding.md) is compiled with FACESCULPT_VOLK and links no loader:
// volk only finds libvulkan.so.1 for a context the library creates itself.
#pragma once

#ifdef FACESCULPT_VOLK
#include <volk.h>
#else
#include <vulkan/vulkan.h>
#endif
