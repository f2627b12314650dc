// The studio's window and GPU front end (docs/studio.md#structure): the GLFW window, its surface
// and swapchain (or none, offscreen), the Vulkan context, the renderer, Dear ImGui's context and
// backends, their descriptor pool and the present fence. Made by create; released on every
// exit path by the destructor, in order, after the device is idle. The window's callbacks
// become InputEvents; nothing here decides what they mean.
//
//   auto app = App::create(options);          // Result: errors name the step that failed
//   while (app->keep_going(f, frames)) { if (*app->begin_frame(f, false)) { ...; app->end_frame(d, v); } }
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "renderer.h"
#include "swapchain.h"
#include "viewport.h"

struct GLFWwindow;

namespace facesculpt {

struct AppOptions {
  int width = 1280, height = 800;
  bool headless = false;    // offscreen even with a display
  bool validation = false;  // the Khronos validation layer; finish() fails on any message
};

class App {
 public:
  // A window when there is a display (and GLFW can open one); offscreen otherwise.
  static Result<std::unique_ptr<App>> create(const AppOptions& options);
  ~App();
  App(const App&) = delete;
  App& operator=(const App&) = delete;

  VulkanContext* context() const { return context_.get(); }
  bool windowed() const { return window_ != nullptr; }
  int width() const { return renderer_->width(); }  // the frame's size
  int height() const { return renderer_->height(); }
  // Frame `f` is to run: offscreen, `frames` of them (at least one); in a window, until it is
  // closed or `frames` have run.
  bool keep_going(long f, std::optional<long> frames) const;
  void close();

  // Starts frame `f`: events polled, the target fitted to the window, Dear ImGui's frame begun.
  // False when there is nothing to draw (minimized). `exercise`: resize, minimize and restore
  // the window on frames 2, 4 and 6 (for the tests).
  Result<bool> begin_frame(long f, bool exercise);
  // The input since the last call, less what the panel takes (docs/studio.md). After the panel.
  std::vector<InputEvent> take_events();
  // Ends the ImGui frame; draws `meshes` in the 3D view of `view` with the panel over them and
  // shows the frame (in the window, or into the offscreen target).
  Status end_frame(const std::vector<MeshDraw>& meshes, const View& view);
  Result<Image> screenshot() { return renderer_->read_pixels(); }
  // Releases everything but the context, then fails if the validation layer said anything.
  Status finish();

  // What the window's callbacks collect between frames.
  struct Input {
    std::vector<InputEvent> events;
    std::optional<Eigen::Vector2d> cursor;  // the last motion's position
  };

 private:
  App() = default;
  Status open_window();
  Status init_imgui();
  void install_callbacks();
  void teardown();

  AppOptions options_;
  bool closed_ = false;
  bool glfw_ = false;
  // Destroyed last, by the member's destructor: everything below is made on it.
  std::unique_ptr<VulkanContext> context_;
  GLFWwindow* window_ = nullptr;
  VkSurfaceKHR surface_ = VK_NULL_HANDLE;
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<Swapchain> swapchain_;
  VkFence present_fence_ = VK_NULL_HANDLE;
  VkDescriptorPool ui_pool_ = VK_NULL_HANDLE;
  bool imgui_ = false, imgui_vulkan_ = false, imgui_glfw_ = false;
  Input input_;
};

}  // namespace facesculpt
