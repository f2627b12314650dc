#include "app.h"

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_vulkan.h>

#include <cstdlib>
#include <string>

#include "camera.h"
#include "vk_check.h"

namespace facesculpt {
namespace {

// Dear ImGui's Vulkan backend reports its own calls' results through a plain function (it
// takes no user pointer): the first failure is kept here and fails the frame that follows.
VkResult imgui_vk_result = VK_SUCCESS;
void on_imgui_vk_result(VkResult r) {
  if (r < 0 && imgui_vk_result == VK_SUCCESS) imgui_vk_result = r;
}

std::optional<Button> button_of(int glfw_button) {
  switch (glfw_button) {
    case GLFW_MOUSE_BUTTON_LEFT: return Button::kLeft;
    case GLFW_MOUSE_BUTTON_RIGHT: return Button::kRight;
    case GLFW_MOUSE_BUTTON_MIDDLE: return Button::kMiddle;
    default: return std::nullopt;
  }
}

Key key_of(int glfw_key) {
  switch (glfw_key) {
    case GLFW_KEY_Z: return Key::kZ;
    case GLFW_KEY_B: return Key::kB;
    case GLFW_KEY_S: return Key::kS;
    case GLFW_KEY_Q: return Key::kQ;
    case GLFW_KEY_ESCAPE: return Key::kEscape;
    default: return Key::kOther;
  }
}

App::Input& input(GLFWwindow* w) { return *static_cast<App::Input*>(glfwGetWindowUserPointer(w)); }

// Where a button went down or up: the last motion before it, not the pointer now (the events
// of a slow frame arrive together).
Eigen::Vector2d cursor(GLFWwindow* w) {
  App::Input& in = input(w);
  if (in.cursor) return *in.cursor;
  double x = 0, y = 0;
  glfwGetCursorPos(w, &x, &y);
  return {x, y};
}

void on_button(GLFWwindow* w, int button, int action, int) {
  auto b = button_of(button);
  if (!b || (action != GLFW_PRESS && action != GLFW_RELEASE)) return;
  input(w).events.push_back(action == GLFW_PRESS ? InputEvent::press(*b, cursor(w))
                                                 : InputEvent::release(*b, cursor(w)));
}

void on_cursor(GLFWwindow* w, double x, double y) {
  input(w).cursor = Eigen::Vector2d(x, y);
  input(w).events.push_back(InputEvent::move({x, y}));
}

void on_scroll(GLFWwindow* w, double, double dy) {
  const bool ctrl =
      glfwGetKey(w, GLFW_KEY_LEFT_CONTROL) == GLFW_PRESS || glfwGetKey(w, GLFW_KEY_RIGHT_CONTROL) == GLFW_PRESS;
  input(w).events.push_back(InputEvent::scroll(dy, ctrl));
}

void on_key(GLFWwindow* w, int key, int, int action, int mods) {
  if (action != GLFW_PRESS) return;  // shortcuts act once per press, not on repeat
  input(w).events.push_back(InputEvent::key_down(key_of(key), mods & GLFW_MOD_CONTROL, mods & GLFW_MOD_SHIFT));
}

}  // namespace

Result<std::unique_ptr<App>> App::create(const AppOptions& options) {
  std::unique_ptr<App> app(new App());
  app->options_ = options;
  const char* display = std::getenv("DISPLAY");
  app->glfw_ = display && *display && !options.headless && glfwInit();
  ContextOptions co;
  co.validation = options.validation;
  if (app->glfw_) {
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    uint32_t n = 0;
    const char** ext = glfwGetRequiredInstanceExtensions(&n);
    for (uint32_t i = 0; ext && i < n; ++i) co.instance_extensions.push_back(ext[i]);
    if (ext) {
      co.device_extensions.push_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
    } else {  // no Vulkan presentation on this display: offscreen
      glfwTerminate();
      app->glfw_ = false;
    }
  }
  auto ctx = VulkanContext::create(co);
  if (!ctx) return ctx;
  app->context_ = std::move(*ctx);
  auto renderer = Renderer::create(app->context(), options.width, options.height);
  if (!renderer) return renderer;
  app->renderer_ = std::move(*renderer);
  if (app->glfw_)
    if (auto st = app->open_window(); !st) return st;
  if (auto st = app->init_imgui(); !st) return st;
  return app;
}

Status App::open_window() {
  window_ = glfwCreateWindow(options_.width, options_.height, "facesculpt studio", nullptr, nullptr);
  if (!window_) return fail(std::string("cannot open a window on ") + std::getenv("DISPLAY"));
  if (glfwCreateWindowSurface(context_->instance(), window_, nullptr, &surface_) != VK_SUCCESS)
    return fail("cannot make a Vulkan surface for the window");
  auto sc = Swapchain::create(context(), surface_, options_.width, options_.height);
  if (!sc) return sc;
  swapchain_ = std::move(*sc);
  VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  if (auto st = studio_check(vkCreateFence(context_->device(), &fi, nullptr, &present_fence_), "vkCreateFence"); !st)
    return st;
  install_callbacks();
  return Ok{};
}

// Ours first: Dear ImGui's GLFW backend, installed after, calls them after its own.
void App::install_callbacks() {
  glfwSetWindowUserPointer(window_, &input_);
  glfwSetMouseButtonCallback(window_, on_button);
  glfwSetCursorPosCallback(window_, on_cursor);
  glfwSetScrollCallback(window_, on_scroll);
  glfwSetKeyCallback(window_, on_key);
}

// Dear ImGui with its Vulkan backend on the renderer's pass, and its GLFW backend in a window.
Status App::init_imgui() {
  ImGui::CreateContext();
  imgui_ = true;
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;
  io.DisplaySize = ImVec2(float(width()), float(height()));
  VkDescriptorPoolSize ps{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 8};
  VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dpi.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
  dpi.maxSets = 8;
  dpi.poolSizeCount = 1;
  dpi.pPoolSizes = &ps;
  if (auto st =
          studio_check(vkCreateDescriptorPool(context_->device(), &dpi, nullptr, &ui_pool_), "vkCreateDescriptorPool");
      !st)
    return st;
  ImGui_ImplVulkan_InitInfo ii{};
  ii.Instance = context_->instance();
  ii.PhysicalDevice = context_->physical_device();
  ii.Device = context_->device();
  ii.QueueFamily = context_->queue_family();
  ii.Queue = context_->queue();
  ii.DescriptorPool = ui_pool_;
  ii.MinImageCount = 2;
  ii.ImageCount = 2;
  ii.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
  ii.CheckVkResultFn = on_imgui_vk_result;
  if (!ImGui_ImplVulkan_Init(&ii, renderer_->render_pass()))
    return fail("studio: Dear ImGui's Vulkan backend did not start");
  imgui_vulkan_ = true;
  if (window_) imgui_glfw_ = ImGui_ImplGlfw_InitForVulkan(window_, true);
  if (window_ && !imgui_glfw_) return fail("studio: Dear ImGui's GLFW backend did not start");
  auto c = renderer_->begin_once();
  if (!c) return c;
  const bool fonts = ImGui_ImplVulkan_CreateFontsTexture(*c);
  if (auto st = renderer_->end_once(*c); !st) return st;
  ImGui_ImplVulkan_DestroyFontUploadObjects();
  if (imgui_vk_result != VK_SUCCESS) return vk_fail("studio: Dear ImGui's font upload", imgui_vk_result);
  if (!fonts) return fail("studio: Dear ImGui's font upload failed");
  return Ok{};
}

App::~App() { teardown(); }

void App::teardown() {
  if (context_)
    if (VkResult r = vkDeviceWaitIdle(context_->device()); r != VK_SUCCESS)
      std::fprintf(stderr, "facesculpt-studio: vkDeviceWaitIdle: %s\n", vk_result_name(r));
  if (imgui_vulkan_) ImGui_ImplVulkan_Shutdown();
  if (imgui_glfw_) ImGui_ImplGlfw_Shutdown();
  if (imgui_) ImGui::DestroyContext();
  imgui_ = imgui_vulkan_ = imgui_glfw_ = false;
  if (ui_pool_) vkDestroyDescriptorPool(context_->device(), ui_pool_, nullptr);
  ui_pool_ = VK_NULL_HANDLE;
  swapchain_.reset();
  if (present_fence_) vkDestroyFence(context_->device(), present_fence_, nullptr);
  present_fence_ = VK_NULL_HANDLE;
  renderer_.reset();
  if (surface_) vkDestroySurfaceKHR(context_->instance(), surface_, nullptr);
  surface_ = VK_NULL_HANDLE;
  if (window_) glfwDestroyWindow(window_);
  window_ = nullptr;
  if (glfw_) glfwTerminate();
  glfw_ = false;
}

Status App::finish() {
  teardown();
  if (options_.validation && context_->validation_messages() > 0)
    return fail(std::to_string(context_->validation_messages()) + " validation messages");
  return Ok{};
}

bool App::keep_going(long f, std::optional<long> frames) const {
  if (!window_) return !closed_ && f < std::max<long>(frames.value_or(1), 1);
  return !glfwWindowShouldClose(window_) && (!frames || f < *frames);
}

void App::close() {
  closed_ = true;
  if (window_) glfwSetWindowShouldClose(window_, GLFW_TRUE);
}

Result<bool> App::begin_frame(long f, bool exercise) {
  ImGuiIO& io = ImGui::GetIO();
  if (window_) {
    glfwPollEvents();
    if (exercise && f == 2) glfwSetWindowSize(window_, 900, 600);
    if (exercise && f == 4) glfwIconifyWindow(window_);
    if (exercise && f == 6) glfwRestoreWindow(window_);
    int fw = 0, fh = 0;
    glfwGetFramebufferSize(window_, &fw, &fh);
    if (fw == 0 || fh == 0) {  // minimized: nothing to draw
      glfwWaitEventsTimeout(0.05);
      return false;
    }
    if (fw != width() || fh != height() || fw != swapchain_->width() || fh != swapchain_->height()) {
      if (auto st = renderer_->resize(fw, fh); !st) return st;
      if (auto st = swapchain_->recreate(fw, fh); !st) return st;
    }
    ImGui_ImplGlfw_NewFrame();
  } else {
    io.DisplaySize = ImVec2(float(width()), float(height()));
  }
  io.DeltaTime = 1.0f / 60;  // steady widget animation whatever the frame time
  ImGui_ImplVulkan_NewFrame();
  ImGui::NewFrame();
  return true;
}

std::vector<InputEvent> App::take_events() {
  const ImGuiIO& io = ImGui::GetIO();
  std::vector<InputEvent> out;
  for (const InputEvent& e : input_.events)
    if (reaches_view(e, io.WantCaptureMouse, io.WantCaptureKeyboard)) out.push_back(e);
  input_.events.clear();
  return out;
}

Status App::end_frame(const std::vector<MeshDraw>& meshes, const View& view) {
  ImGui::Render();
  if (imgui_vk_result != VK_SUCCESS) return vk_fail("studio: Dear ImGui's Vulkan backend", imgui_vk_result);
  VkCommandBuffer cmd = renderer_->frame_command_buffer();
  if (auto st = studio_check(vkResetCommandBuffer(cmd, 0), "vkResetCommandBuffer"); !st) return st;
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  if (auto st = studio_check(vkBeginCommandBuffer(cmd, &bi), "vkBeginCommandBuffer"); !st) return st;
  const VkRect2D vp{{kPanelWidth, 0}, {uint32_t(std::max(0, width() - kPanelWidth)), uint32_t(height())}};
  if (auto st = renderer_->draw(meshes, view_projection(view), (view.eye - view.target).normalized(), vp,
                                ImGui::GetDrawData(), cmd);
      !st)
    return st;
  if (!window_) {
    if (auto st = studio_check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer"); !st) return st;
    return renderer_->submit(cmd);
  }
  auto presented = swapchain_->present(cmd, renderer_->color_image(), width(), height(), present_fence_);
  if (!presented) return presented;
  if (*presented) return Ok{};
  int fw = 0, fh = 0;  // out of date: fitted to the window as it is now
  glfwGetFramebufferSize(window_, &fw, &fh);
  if (fw > 0 && fh > 0) return swapchain_->recreate(fw, fh);
  return Ok{};
}

}  // namespace facesculpt
