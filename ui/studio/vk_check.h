// The studio's Vulkan calls as values: Ok, or "studio: WHAT: VK_ERROR_..." for a failed call.
#pragma once

#include <string>

#include "vulkan/vulkan_context.h"

namespace facesculpt {

inline Status studio_check(VkResult r, const char* what) {
  if (r != VK_SUCCESS) return vk_fail(std::string("studio: ") + what, r);
  return Ok{};
}

}  // namespace facesculpt
