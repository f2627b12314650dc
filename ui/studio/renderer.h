// The studio's renderer: the face (bound straight from the solver's device buffer, or from an
// upload on the CPU backend), the skull and jaw beside it, and Dear ImGui's panels, into an
// offscreen colour + depth target that is read back for screenshots or copied to a window.
#pragma once

#include <vulkan/vulkan.h>

#include <memory>

#include "software_render.h"
#include "vulkan/vulkan_context.h"

struct ImDrawData;

namespace facesculpt {

struct MeshDraw {
  VkBuffer vertices = VK_NULL_HANDLE;  // {vec4 position, vec4 normal} per vertex
  VkBuffer indices = VK_NULL_HANDLE;   // uint32 triangles
  uint32_t index_count = 0;
  float color[4] = {0.8f, 0.8f, 0.8f, 1};
  float offset[3] = {0, 0, 0};
  float scale = 1;
  bool transparent = false;    // blended over the scene, not writing depth (the region spheres)
  bool vertex_colors = false;  // the normals' w holds packed 8-bit RGB (mesh.vert)
};

class Renderer {
 public:
  static Result<std::unique_ptr<Renderer>> create(VulkanContext* context, int width, int height);
  ~Renderer();
  Status resize(int width, int height);
  int width() const { return width_; }
  int height() const { return height_; }
  VkRenderPass render_pass() const { return pass_; }
  VkImage color_image() const { return color_; }  // TRANSFER_SRC_OPTIMAL after a frame

  // One frame: meshes in the viewport rectangle (pixels), then the UI over the whole target.
  // clip_from_head is the viewport's projection (OpenGL conventions; flipped for Vulkan here).
  Status draw(const std::vector<MeshDraw>& meshes, const Eigen::Matrix4d& clip_from_head, const Vec3& light,
              const VkRect2D& viewport, ImDrawData* ui, VkCommandBuffer cmd);
  // Reads the last frame back (RGB rows top to bottom).
  Result<Image> read_pixels();

  // A one-time command buffer, submitted and waited for.
  Result<VkCommandBuffer> begin_once();
  Status end_once(VkCommandBuffer cmd);
  Status submit(VkCommandBuffer cmd);
  VkCommandBuffer frame_command_buffer() const { return frame_cmd_; }

 private:
  Renderer() = default;
  Status make_pass();       // clear colour and depth; the colour ends ready to be copied out
  Status make_pipelines();  // the meshes, opaque and alpha-blended
  Status make_commands();   // the pool, the frame's and one-time command buffers, their fence
  Status make_targets();
  void destroy_targets();

  VulkanContext* ctx_ = nullptr;
  int width_ = 0, height_ = 0;
  VkRenderPass pass_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE, blended_ = VK_NULL_HANDLE;
  VkImage color_ = VK_NULL_HANDLE, depth_ = VK_NULL_HANDLE;
  VkDeviceMemory color_mem_ = VK_NULL_HANDLE, depth_mem_ = VK_NULL_HANDLE;
  VkImageView color_view_ = VK_NULL_HANDLE, depth_view_ = VK_NULL_HANDLE;
  VkFramebuffer framebuffer_ = VK_NULL_HANDLE;
  Buffer readback_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer frame_cmd_ = VK_NULL_HANDLE, once_cmd_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
};

}  // namespace facesculpt
