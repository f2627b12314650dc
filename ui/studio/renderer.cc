#include "renderer.h"

#include <imgui.h>
#include <imgui_impl_vulkan.h>

#include <cstdio>
#include <cstring>

#include "vk_check.h"

namespace facesculpt {
namespace {

const std::vector<uint32_t> kMeshVert = {
#include "mesh.vert.inc"
};
const std::vector<uint32_t> kMeshFrag = {
#include "mesh.frag.inc"
};

constexpr VkFormat kColorFormat = VK_FORMAT_R8G8B8A8_UNORM, kDepthFormat = VK_FORMAT_D32_SFLOAT;

struct Push {
  float clip_from_head[16];
  float color[4], offset[4], light[4];
};

VkResult module(VkDevice d, const std::vector<uint32_t>& words, VkShaderModule* m) {
  VkShaderModuleCreateInfo ci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  ci.codeSize = words.size() * 4;
  ci.pCode = words.data();
  return vkCreateShaderModule(d, &ci, nullptr, m);
}

// For destructors, which cannot pass an error up: the device idle before anything is freed.
void wait_idle(VkDevice d) {
  if (VkResult r = vkDeviceWaitIdle(d); r != VK_SUCCESS)
    std::fprintf(stderr, "facesculpt-studio: vkDeviceWaitIdle: %s\n", vk_result_name(r));
}

}  // namespace

Result<std::unique_ptr<Renderer>> Renderer::create(VulkanContext* ctx, int width, int height) {
  std::unique_ptr<Renderer> r(new Renderer());
  r->ctx_ = ctx;
  if (auto st = r->make_pass(); !st) return st;
  if (auto st = r->make_pipelines(); !st) return st;
  if (auto st = r->make_commands(); !st) return st;
  if (auto st = r->resize(width, height); !st) return st;
  return r;
}

Status Renderer::make_pass() {
  VkDevice d = ctx_->device();
  // Render pass: clear colour and depth; the colour ends ready to be copied out.
  VkAttachmentDescription att[2] = {};
  att[0].format = kColorFormat;
  att[0].samples = VK_SAMPLE_COUNT_1_BIT;
  att[0].loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
  att[0].storeOp = VK_ATTACHMENT_STORE_OP_STORE;
  att[0].stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
  att[0].stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
  att[0].initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  att[0].finalLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
  att[1] = att[0];
  att[1].format = kDepthFormat;
  att[1].storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
  att[1].finalLayout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL;
  VkAttachmentReference cref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
  VkAttachmentReference dref{1, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
  VkSubpassDescription sub{};
  sub.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
  sub.colorAttachmentCount = 1;
  sub.pColorAttachments = &cref;
  sub.pDepthStencilAttachment = &dref;
  VkSubpassDependency dep[2] = {};
  dep[0].srcSubpass = VK_SUBPASS_EXTERNAL;
  dep[0].dstSubpass = 0;
  dep[0].srcStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
  dep[0].srcAccessMask = VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
  dep[0].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT;
  dep[0].dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
  dep[1].srcSubpass = 0;
  dep[1].dstSubpass = VK_SUBPASS_EXTERNAL;
  dep[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
  dep[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
  dep[1].dstStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
  dep[1].dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
  VkRenderPassCreateInfo rp{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
  rp.attachmentCount = 2;
  rp.pAttachments = att;
  rp.subpassCount = 1;
  rp.pSubpasses = &sub;
  rp.dependencyCount = 2;
  rp.pDependencies = dep;
  if (auto st = studio_check(vkCreateRenderPass(d, &rp, nullptr, &pass_), "vkCreateRenderPass"); !st) return st;
  return Ok{};
}

Status Renderer::make_pipelines() {
  VkDevice d = ctx_->device();
  // The mesh pipeline.
  VkPushConstantRange range{VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(Push)};
  VkPipelineLayoutCreateInfo pl{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  pl.pushConstantRangeCount = 1;
  pl.pPushConstantRanges = &range;
  if (auto st = studio_check(vkCreatePipelineLayout(d, &pl, nullptr, &layout_), "vkCreatePipelineLayout"); !st)
    return st;
  VkShaderModule vs = VK_NULL_HANDLE, fs = VK_NULL_HANDLE;  // destroyed below, made or not
  VkResult res = module(d, kMeshVert, &vs);
  if (res == VK_SUCCESS) res = module(d, kMeshFrag, &fs);
  const VkPipelineShaderStageCreateInfo stages[2] = {
      {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_VERTEX_BIT, vs, "main"},
      {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_FRAGMENT_BIT, fs, "main"}};
  VkVertexInputBindingDescription bind{0, 32, VK_VERTEX_INPUT_RATE_VERTEX};
  VkVertexInputAttributeDescription attrs[2] = {{0, 0, VK_FORMAT_R32G32B32A32_SFLOAT, 0},
                                                {1, 0, VK_FORMAT_R32G32B32A32_SFLOAT, 16}};
  VkPipelineVertexInputStateCreateInfo vi{VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
  vi.vertexBindingDescriptionCount = 1;
  vi.pVertexBindingDescriptions = &bind;
  vi.vertexAttributeDescriptionCount = 2;
  vi.pVertexAttributeDescriptions = attrs;
  VkPipelineInputAssemblyStateCreateInfo ia{VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO};
  ia.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST;
  VkPipelineViewportStateCreateInfo vp{VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO};
  vp.viewportCount = 1;
  vp.scissorCount = 1;
  VkPipelineRasterizationStateCreateInfo rs{VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO};
  rs.polygonMode = VK_POLYGON_MODE_FILL;
  rs.cullMode = VK_CULL_MODE_NONE;  // the meshes are seen from both sides (inside the mouth, say)
  rs.lineWidth = 1;
  VkPipelineMultisampleStateCreateInfo ms{VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO};
  ms.rasterizationSamples = VK_SAMPLE_COUNT_1_BIT;
  VkPipelineDepthStencilStateCreateInfo ds{VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO};
  ds.depthTestEnable = VK_TRUE;
  ds.depthWriteEnable = VK_TRUE;
  ds.depthCompareOp = VK_COMPARE_OP_LESS;
  VkPipelineColorBlendAttachmentState blend{};
  blend.colorWriteMask = 0xf;
  VkPipelineColorBlendStateCreateInfo cb{VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO};
  cb.attachmentCount = 1;
  cb.pAttachments = &blend;
  const VkDynamicState dyn[2] = {VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
  VkPipelineDynamicStateCreateInfo dy{VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO};
  dy.dynamicStateCount = 2;
  dy.pDynamicStates = dyn;
  VkGraphicsPipelineCreateInfo gp{VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO};
  gp.stageCount = 2;
  gp.pStages = stages;
  gp.pVertexInputState = &vi;
  gp.pInputAssemblyState = &ia;
  gp.pViewportState = &vp;
  gp.pRasterizationState = &rs;
  gp.pMultisampleState = &ms;
  gp.pDepthStencilState = &ds;
  gp.pColorBlendState = &cb;
  gp.pDynamicState = &dy;
  gp.layout = layout_;
  gp.renderPass = pass_;
  if (res == VK_SUCCESS) res = vkCreateGraphicsPipelines(d, VK_NULL_HANDLE, 1, &gp, nullptr, &pipeline_);
  // The same, alpha-blended without depth writes.
  VkPipelineColorBlendAttachmentState over = blend;
  over.blendEnable = VK_TRUE;
  over.srcColorBlendFactor = VK_BLEND_FACTOR_SRC_ALPHA;
  over.dstColorBlendFactor = VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA;
  over.colorBlendOp = VK_BLEND_OP_ADD;
  over.srcAlphaBlendFactor = VK_BLEND_FACTOR_ONE;
  over.dstAlphaBlendFactor = VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA;
  over.alphaBlendOp = VK_BLEND_OP_ADD;
  cb.pAttachments = &over;
  ds.depthWriteEnable = VK_FALSE;
  if (res == VK_SUCCESS) res = vkCreateGraphicsPipelines(d, VK_NULL_HANDLE, 1, &gp, nullptr, &blended_);
  vkDestroyShaderModule(d, vs, nullptr);
  vkDestroyShaderModule(d, fs, nullptr);
  return studio_check(res, "vkCreateGraphicsPipelines");
}

Status Renderer::make_commands() {
  VkDevice d = ctx_->device();
  VkCommandPoolCreateInfo cp{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  cp.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  cp.queueFamilyIndex = ctx_->queue_family();
  if (auto st = studio_check(vkCreateCommandPool(d, &cp, nullptr, &pool_), "vkCreateCommandPool"); !st) return st;
  VkCommandBuffer cmds[2];
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = pool_;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 2;
  if (auto st = studio_check(vkAllocateCommandBuffers(d, &ai, cmds), "vkAllocateCommandBuffers"); !st) return st;
  frame_cmd_ = cmds[0];
  once_cmd_ = cmds[1];
  VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  if (auto st = studio_check(vkCreateFence(d, &fi, nullptr, &fence_), "vkCreateFence"); !st) return st;
  return Ok{};
}

Renderer::~Renderer() {
  if (!ctx_) return;
  VkDevice d = ctx_->device();
  wait_idle(d);
  destroy_targets();
  if (fence_) vkDestroyFence(d, fence_, nullptr);
  if (pool_) vkDestroyCommandPool(d, pool_, nullptr);
  if (pipeline_) vkDestroyPipeline(d, pipeline_, nullptr);
  if (blended_) vkDestroyPipeline(d, blended_, nullptr);
  if (layout_) vkDestroyPipelineLayout(d, layout_, nullptr);
  if (pass_) vkDestroyRenderPass(d, pass_, nullptr);
}

void Renderer::destroy_targets() {
  VkDevice d = ctx_->device();
  if (framebuffer_) vkDestroyFramebuffer(d, framebuffer_, nullptr);
  for (VkImageView v : {color_view_, depth_view_})
    if (v) vkDestroyImageView(d, v, nullptr);
  for (VkImage i : {color_, depth_})
    if (i) vkDestroyImage(d, i, nullptr);
  for (VkDeviceMemory m : {color_mem_, depth_mem_})
    if (m) vkFreeMemory(d, m, nullptr);
  framebuffer_ = VK_NULL_HANDLE;
  color_view_ = depth_view_ = VK_NULL_HANDLE;
  color_ = depth_ = VK_NULL_HANDLE;
  color_mem_ = depth_mem_ = VK_NULL_HANDLE;
  readback_.reset();
}

Status Renderer::resize(int width, int height) {
  if (width < 1 || height < 1) return fail("studio: the target must be at least 1 x 1 pixels");
  if (auto st = studio_check(vkDeviceWaitIdle(ctx_->device()), "vkDeviceWaitIdle"); !st) return st;
  destroy_targets();
  width_ = width;
  height_ = height;
  return make_targets();
}

Status Renderer::make_targets() {
  VkDevice d = ctx_->device();
  auto image = [&](VkFormat format, VkImageUsageFlags usage, VkImageAspectFlags aspect, VkImage* img,
                   VkDeviceMemory* mem, VkImageView* view) -> Status {
    VkImageCreateInfo ci{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    ci.imageType = VK_IMAGE_TYPE_2D;
    ci.format = format;
    ci.extent = {uint32_t(width_), uint32_t(height_), 1};
    ci.mipLevels = 1;
    ci.arrayLayers = 1;
    ci.samples = VK_SAMPLE_COUNT_1_BIT;
    ci.tiling = VK_IMAGE_TILING_OPTIMAL;
    ci.usage = usage;
    ci.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    if (auto st = studio_check(vkCreateImage(d, &ci, nullptr, img), "vkCreateImage"); !st) return st;
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(d, *img, &req);
    int type = ctx_->find_memory_type(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    if (type < 0) type = ctx_->find_memory_type(req.memoryTypeBits, 0);
    VkMemoryAllocateInfo mi{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    mi.allocationSize = req.size;
    mi.memoryTypeIndex = uint32_t(type);
    if (auto st = studio_check(vkAllocateMemory(d, &mi, nullptr, mem), "vkAllocateMemory"); !st) return st;
    if (auto st = studio_check(vkBindImageMemory(d, *img, *mem, 0), "vkBindImageMemory"); !st) return st;
    VkImageViewCreateInfo vi{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    vi.image = *img;
    vi.viewType = VK_IMAGE_VIEW_TYPE_2D;
    vi.format = format;
    vi.subresourceRange = {aspect, 0, 1, 0, 1};
    return studio_check(vkCreateImageView(d, &vi, nullptr, view), "vkCreateImageView");
  };
  if (auto st = image(kColorFormat, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                      VK_IMAGE_ASPECT_COLOR_BIT, &color_, &color_mem_, &color_view_);
      !st)
    return st;
  if (auto st = image(kDepthFormat, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT, VK_IMAGE_ASPECT_DEPTH_BIT, &depth_,
                      &depth_mem_, &depth_view_);
      !st)
    return st;
  const VkImageView views[2] = {color_view_, depth_view_};
  VkFramebufferCreateInfo fb{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
  fb.renderPass = pass_;
  fb.attachmentCount = 2;
  fb.pAttachments = views;
  fb.width = uint32_t(width_);
  fb.height = uint32_t(height_);
  fb.layers = 1;
  if (auto st = studio_check(vkCreateFramebuffer(d, &fb, nullptr, &framebuffer_), "vkCreateFramebuffer"); !st)
    return st;
  auto rb =
      ctx_->create_buffer(VkDeviceSize(width_) * height_ * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::kReadback);
  if (!rb) return fail(rb.error());
  readback_ = std::move(*rb);
  return Ok{};
}

Status Renderer::draw(const std::vector<MeshDraw>& meshes, const Eigen::Matrix4d& clip_from_head, const Vec3& light,
                      const VkRect2D& viewport, ImDrawData* ui, VkCommandBuffer cmd) {
  // The solver's compute writes (the face buffer) before the vertex reads.
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_HOST_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT | VK_ACCESS_INDEX_READ_BIT;
  vkCmdPipelineBarrier(
      cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_HOST_BIT,
      VK_PIPELINE_STAGE_VERTEX_INPUT_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
  VkClearValue clear[2];
  clear[0].color = {{0.13f, 0.14f, 0.16f, 1}};
  clear[1].depthStencil = {1, 0};
  VkRenderPassBeginInfo bi{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
  bi.renderPass = pass_;
  bi.framebuffer = framebuffer_;
  bi.renderArea = {{0, 0}, {uint32_t(width_), uint32_t(height_)}};
  bi.clearValueCount = 2;
  bi.pClearValues = clear;
  vkCmdBeginRenderPass(cmd, &bi, VK_SUBPASS_CONTENTS_INLINE);
  if (viewport.extent.width > 0 && viewport.extent.height > 0) {
    VkViewport v{float(viewport.offset.x),
                 float(viewport.offset.y),
                 float(viewport.extent.width),
                 float(viewport.extent.height),
                 0,
                 1};
    vkCmdSetViewport(cmd, 0, 1, &v);
    vkCmdSetScissor(cmd, 0, 1, &viewport);
    // OpenGL clip space (y up, z in [-1, 1]) to Vulkan's (y down, z in [0, 1]).
    Eigen::Matrix4d gl_to_vk;
    gl_to_vk << 1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 0.5, 0.5, 0, 0, 0, 1;
    const Eigen::Matrix4f clip = (gl_to_vk * clip_from_head).cast<float>();
    // Opaque meshes first, then the transparent ones over them.
    std::vector<const MeshDraw*> order;
    for (const MeshDraw& m : meshes)
      if (!m.transparent) order.push_back(&m);
    for (const MeshDraw& m : meshes)
      if (m.transparent) order.push_back(&m);
    for (const MeshDraw* mp : order) {
      const MeshDraw& m = *mp;
      if (!m.vertices || !m.indices || !m.index_count) continue;
      vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, m.transparent ? blended_ : pipeline_);
      Push p;
      std::memcpy(p.clip_from_head, clip.data(), sizeof p.clip_from_head);  // column-major, as GLSL
      std::memcpy(p.color, m.color, sizeof p.color);
      p.offset[0] = m.offset[0], p.offset[1] = m.offset[1], p.offset[2] = m.offset[2], p.offset[3] = m.scale;
      p.light[0] = float(light.x()), p.light[1] = float(light.y()), p.light[2] = float(light.z());
      p.light[3] = m.vertex_colors ? 1.f : 0.f;
      vkCmdPushConstants(cmd, layout_, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof p, &p);
      const VkDeviceSize zero = 0;
      vkCmdBindVertexBuffers(cmd, 0, 1, &m.vertices, &zero);
      vkCmdBindIndexBuffer(cmd, m.indices, 0, VK_INDEX_TYPE_UINT32);
      vkCmdDrawIndexed(cmd, m.index_count, 1, 0, 0, 0);
    }
  }
  if (ui) ImGui_ImplVulkan_RenderDrawData(ui, cmd);
  vkCmdEndRenderPass(cmd);
  return Ok{};
}

Result<Image> Renderer::read_pixels() {
  auto c = begin_once();
  if (!c) return fail(c.error());
  VkBufferImageCopy region{};
  region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  region.imageExtent = {uint32_t(width_), uint32_t(height_), 1};
  vkCmdCopyImageToBuffer(*c, color_, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback_.handle(), 1, &region);
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
  vkCmdPipelineBarrier(*c, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr, 0,
                       nullptr);
  if (auto st = end_once(*c); !st) return fail(st.error());
  Image img;
  img.width = width_;
  img.height = height_;
  img.rgb.resize(size_t(width_) * height_ * 3);
  std::vector<uint8_t> px(size_t(width_) * height_ * 4);
  if (auto st = readback_.read(0, px.data(), px.size()); !st) return fail(st.error());
  for (size_t i = 0; i < size_t(width_) * height_; ++i)
    for (int c3 = 0; c3 < 3; ++c3) img.rgb[3 * i + c3] = px[4 * i + c3];
  return img;
}

Result<VkCommandBuffer> Renderer::begin_once() {
  if (auto st = studio_check(vkResetCommandBuffer(once_cmd_, 0), "vkResetCommandBuffer"); !st) return fail(st.error());
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  if (auto st = studio_check(vkBeginCommandBuffer(once_cmd_, &bi), "vkBeginCommandBuffer"); !st)
    return fail(st.error());
  return once_cmd_;
}

Status Renderer::end_once(VkCommandBuffer cmd) {
  if (auto st = studio_check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer"); !st) return st;
  return submit(cmd);
}

Status Renderer::submit(VkCommandBuffer cmd) {
  VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cmd;
  if (auto st = studio_check(vkResetFences(ctx_->device(), 1, &fence_), "vkResetFences"); !st) return st;
  if (auto st = studio_check(vkQueueSubmit(ctx_->queue(), 1, &si, fence_), "vkQueueSubmit"); !st) return st;
  return studio_check(vkWaitForFences(ctx_->device(), 1, &fence_, VK_TRUE, UINT64_MAX), "vkWaitForFences");
}

}  // namespace facesculpt
