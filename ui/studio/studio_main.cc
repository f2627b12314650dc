// facesculpt-studio: the sculpting UI (issue 7). This first slice renders offscreen: the face
// from the solver's own device buffer, the skull and jaw beside it, the Dear ImGui panel on the
// left; it applies a sculpt script through the same Editor, runs frames, writes a screenshot,
// and picks the vertex under a pixel. The GLFW window is the next step (docs/studio.md).
#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_vulkan.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>

#include "../cli/args.h"
#include "../cli/script_ops.h"
#include "bvh.h"
#include "editor/editor.h"
#include "editor/face_export.h"
#include "model/model_io.h"
#include "renderer.h"
#include "swapchain.h"
#include "solver/gauss_newton.h"
#include "vulkan_solver.h"

namespace facesculpt {
namespace {

using cli::Args;
using cli::Command;

const Command kStudio = {
    "facesculpt-studio",
    "Interactive face sculpting. This build renders offscreen: --script applies a sculpt script\n"
    "(docs/script.md) through the studio's editor, --frames N runs N frames and prints their\n"
    "timings as JSON, --screenshot writes the last frame (UI included) to a PNG, --pick X,Y prints\n"
    "the vertex under that pixel. See docs/studio.md.",
    "[--model MODEL] [--open SESSION] [--script EDITS.json] [--screenshot OUT.png] [--frames N] [--pick X,Y]",
    {{"model", "MODEL", "model file", std::string(FACESCULPT_SOURCE_DIR) + "/build/default.fsm"},
     {"open", "SESSION", "continue a session saved by the studio or facesculpt sculpt", ""},
     {"save", "SESSION", "save the session (every op, the UI's included) when the studio exits", ""},
     {"script", "EDITS.json", "sculpt script applied before the frames", ""},
     {"screenshot", "OUT.png", "write the last frame to a PNG", ""},
     {"frames", "N", "frames to run", "1"},
     {"pick", "X,Y", "print the face vertex under pixel (X, Y)", ""},
     {"project", "VERTEX", "print the pixel where a face vertex is drawn", ""},
     {"width", "W", "window width (pixels)", "1280"},
     {"height", "H", "window height (pixels)", "800"},
     {"backend", "B", "vulkan (falls back to cpu) or cpu", "vulkan"},
     {"validation", "", "enable the Khronos validation layer; any message fails the run", ""},
     {"headless", "", "render offscreen even when a display is present", ""},
     {"exercise-window", "", "resize, minimize and restore the window during the frames (for tests)", ""}}};

constexpr int kPanelWidth = 320;  // the UI panel on the left; the 3D view fills the rest
constexpr double kBonesBeside = 230;  // mm: the skull and jaw to the right of the face

// The camera of the 3D view: looking at the face and the bones beside it, from the front,
// turned by `yaw` and `pitch` (radians) about its target.
View camera_view(const Model& m, int width, int height, double yaw = 0, double pitch = 0, double distance = 1000,
                 const Vec3& pan = Vec3::Zero()) {
  Vec3 lo, hi;
  bounds(m.mean_face, &lo, &hi);
  View v;
  v.target = 0.5 * (lo + hi) + Vec3(0.5 * kBonesBeside, 0, 0) + pan;
  v.eye = v.target + distance * Vec3(std::sin(yaw) * std::cos(pitch), std::sin(pitch), std::cos(yaw) * std::cos(pitch));
  v.fov_deg = 30;
  v.width = std::max(1, width - kPanelWidth);
  v.height = std::max(1, height);
  return v;
}

// {vec4 position, vec4 normal} rows for a mesh.
std::vector<float> vertex_rows(const std::vector<Vec3>& V, const std::vector<Vec3>& N) {
  std::vector<float> f(V.size() * 8);
  for (size_t i = 0; i < V.size(); ++i) {
    for (int c = 0; c < 3; ++c) f[8 * i + c] = float(V[i][c]), f[8 * i + 4 + c] = float(N[i][c]);
    f[8 * i + 3] = 1;
    f[8 * i + 7] = 0;
  }
  return f;
}

std::vector<std::vector<int>> polygons(const std::vector<Triangle>& T) {
  std::vector<std::vector<int>> F;
  for (const Triangle& t : T) F.push_back({t.a, t.b, t.c});
  return F;
}

// A unit sphere (#V x {position, normal} rows; triangles), for the region of influence.
void unit_sphere(std::vector<float>* rows, std::vector<uint32_t>* tris) {
  const int rings = 16, segments = 32;
  std::vector<Vec3> V, N;
  for (int i = 0; i <= rings; ++i)
    for (int j = 0; j <= segments; ++j) {
      const double th = M_PI * i / rings, ph = 2 * M_PI * j / segments;
      V.push_back(Vec3(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph)));
    }
  *rows = vertex_rows(V, V);
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      const uint32_t a = i * (segments + 1) + j, b = a + segments + 1;
      tris->insert(tris->end(), {a, b, a + 1, a + 1, b, b + 1});
    }
}

struct GpuMesh {
  Buffer vertices, indices;
  uint32_t count = 0;
};

Result<Buffer> upload_buffer(VulkanContext* ctx, const void* data, size_t bytes, VkBufferUsageFlags usage) {
  auto b = ctx->create_buffer(bytes, usage, MemoryUse::kUpload);
  if (!b) return b;
  std::memcpy(b->mapped(), data, bytes);
  return b;
}

// The face vertex under pixel (x, y) of the window, or -1: a ray through the 3D view.
int pick(const View& view, const std::vector<Vec3>& face, const std::vector<Triangle>& tris, const TriangleBvh& bvh,
         double x, double y) {
  const double px = x - kPanelWidth, py = y;
  if (px < 0 || px >= view.width || py < 0 || py >= view.height) return -1;
  const Eigen::Matrix4d inv = view_projection(view).inverse();
  const Eigen::Vector2d ndc = pixels_to_ndc(view, {px, py});
  Eigen::Vector4d a = inv * Eigen::Vector4d(ndc.x(), ndc.y(), -1, 1), b = inv * Eigen::Vector4d(ndc.x(), ndc.y(), 1, 1);
  const Vec3 o = a.head<3>() / a.w(), d = (b.head<3>() / b.w() - o).normalized();
  int t = -1;
  const double hit = bvh.first_hit(o, d, 0, &t);
  if (t < 0 || !std::isfinite(hit)) return -1;
  const Vec3 p = o + hit * d;
  int best = tris[t].a;
  for (int v : {tris[t].b, tris[t].c})
    if ((face[v] - p).norm() < (face[best] - p).norm()) best = v;
  return best;
}

int run(int argc, char** argv) {
  auto args = Args::parse(kStudio, argc, argv, 1);
  if (!args) return std::fprintf(stderr, "%s\n", args.error().c_str()), 2;
  if (args->help()) return std::printf("%s", cli::help_text(kStudio).c_str()), 0;
  auto frames = args->get_int("frames", 0, 1000000);
  auto width = args->get_int("width", 64, 8192), height = args->get_int("height", 64, 8192);
  if (!frames || !width || !height)
    return std::fprintf(stderr, "%s\n", (!frames ? frames : !width ? width : height).error().c_str()), 2;
  double pick_x = -1, pick_y = -1;
  if (args->has("pick") && std::sscanf(args->get("pick").c_str(), "%lf,%lf", &pick_x, &pick_y) != 2)
    return std::fprintf(stderr, "facesculpt-studio: --pick wants X,Y\n"), 2;
  auto model = load_model(args->get("model"));
  if (!model) return std::fprintf(stderr, "facesculpt-studio: %s\n", model.error().c_str()), 1;
  const std::string model_id = cli::model_identity(args->get("model"));
  cli::Session session;  // what --save writes: every op so far
  if (args->has("open")) {
    auto s = cli::read_session(args->get("open"), model_id);
    if (!s) return std::fprintf(stderr, "facesculpt-studio: %s\n", s.error().c_str()), 1;
    session = *s;
  }
  const nlohmann::json prior = session.ops;
  nlohmann::json ops = nlohmann::json::array();
  if (args->has("script")) {
    auto checked = cli::read_script(args->get("script"), *model);
    if (!checked) return std::fprintf(stderr, "facesculpt-studio: %s\n", checked.error().c_str()), 1;
    ops = std::move(*checked);
  }

  // A window when there is a display (and GLFW can open one); offscreen otherwise.
  const char* display = std::getenv("DISPLAY");
  bool windowed = display && *display && !args->flag("headless") && glfwInit();
  ContextOptions co;
  co.validation = args->flag("validation");
  if (windowed) {
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    uint32_t n = 0;
    const char** ext = glfwGetRequiredInstanceExtensions(&n);
    if (!ext) windowed = false;
    for (uint32_t i = 0; windowed && i < n; ++i) co.instance_extensions.push_back(ext[i]);
    if (windowed) co.device_extensions.push_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
  }
  auto ctx = VulkanContext::create(co);
  if (!ctx) return std::fprintf(stderr, "facesculpt-studio: %s\n", ctx.error().c_str()), 1;
  VulkanContext* context = ctx->get();
  Editor editor(std::move(*model), session.seed);
  GaussNewtonSolver cpu;
  std::unique_ptr<VulkanSolver> vulkan;
  if (args->get("backend") == "vulkan") {
    auto vs = VulkanSolver::create(context, editor.model());
    if (vs) vulkan = std::move(*vs);
    else std::fprintf(stderr, "facesculpt-studio: vulkan solver unavailable (%s); using the cpu backend\n", vs.error().c_str());
  }
  editor.set_solver(vulkan ? static_cast<Solver*>(vulkan.get()) : &cpu);
  const std::string backend = vulkan ? "vulkan" : "cpu";
  const std::string path = vulkan ? "face drawn from the solver's device buffer" : "face uploaded each change (cpu backend)";

  auto renderer = Renderer::create(context, int(*width), int(*height));
  if (!renderer) return std::fprintf(stderr, "facesculpt-studio: %s\n", renderer.error().c_str()), 1;
  Renderer& R = **renderer;

  // Dear ImGui with its Vulkan backend on the renderer's pass; no platform window yet.
  GLFWwindow* window = nullptr;
  VkSurfaceKHR surface = VK_NULL_HANDLE;
  std::unique_ptr<Swapchain> swapchain;
  VkFence present_fence = VK_NULL_HANDLE;
  if (windowed) {
    window = glfwCreateWindow(int(*width), int(*height), "facesculpt studio", nullptr, nullptr);
    if (!window) return std::fprintf(stderr, "facesculpt-studio: cannot open a window on %s\n", display), 1;
    if (glfwCreateWindowSurface(context->instance(), window, nullptr, &surface) != VK_SUCCESS)
      return std::fprintf(stderr, "facesculpt-studio: cannot make a Vulkan surface for the window\n"), 1;
    auto sc = Swapchain::create(context, surface, int(*width), int(*height));
    if (!sc) return std::fprintf(stderr, "facesculpt-studio: %s\n", sc.error().c_str()), 1;
    swapchain = std::move(*sc);
    VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    vkCreateFence(context->device(), &fi, nullptr, &present_fence);
  }
  ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.IniFilename = nullptr;
  io.DisplaySize = ImVec2(float(*width), float(*height));
  VkDescriptorPoolSize ps{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 8};
  VkDescriptorPoolCreateInfo dpi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  dpi.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
  dpi.maxSets = 8;
  dpi.poolSizeCount = 1;
  dpi.pPoolSizes = &ps;
  VkDescriptorPool ui_pool;
  vkCreateDescriptorPool(context->device(), &dpi, nullptr, &ui_pool);
  ImGui_ImplVulkan_InitInfo ii{};
  ii.Instance = context->instance();
  ii.PhysicalDevice = context->physical_device();
  ii.Device = context->device();
  ii.QueueFamily = context->queue_family();
  ii.Queue = context->queue();
  ii.DescriptorPool = ui_pool;
  ii.MinImageCount = 2;
  ii.ImageCount = 2;
  ii.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
  ImGui_ImplVulkan_Init(&ii, R.render_pass());
  if (window) ImGui_ImplGlfw_InitForVulkan(window, true);
  {
    auto c = R.begin_once();
    if (!c) return std::fprintf(stderr, "facesculpt-studio: %s\n", c.error().c_str()), 1;
    ImGui_ImplVulkan_CreateFontsTexture(*c);
    if (auto st = R.end_once(*c); !st) return std::fprintf(stderr, "facesculpt-studio: %s\n", st.error().c_str()), 1;
    ImGui_ImplVulkan_DestroyFontUploadObjects();
  }

  // Meshes: index buffers once; the face from the solver (vulkan) or uploaded; bones uploaded.
  const std::vector<Triangle> face_tris = triangulate(editor.model().faces);
  auto index_buffer = [&](const std::vector<Triangle>& T) {
    std::vector<uint32_t> idx;
    for (const Triangle& t : T) idx.insert(idx.end(), {uint32_t(t.a), uint32_t(t.b), uint32_t(t.c)});
    return upload_buffer(context, idx.data(), idx.size() * 4, VK_BUFFER_USAGE_INDEX_BUFFER_BIT);
  };
  GpuMesh face, skull, jaw;
  auto fi = index_buffer(face_tris), si = index_buffer(editor.model().skull.triangles),
       ji = index_buffer(editor.model().jaw.triangles);
  if (!fi || !si || !ji) return std::fprintf(stderr, "facesculpt-studio: index buffers\n"), 1;
  face.indices = std::move(*fi);
  skull.indices = std::move(*si);
  jaw.indices = std::move(*ji);
  face.count = uint32_t(face_tris.size() * 3);
  skull.count = uint32_t(editor.model().skull.triangles.size() * 3);
  jaw.count = uint32_t(editor.model().jaw.triangles.size() * 3);
  GpuMesh sphere;
  {
    std::vector<float> rows;
    std::vector<uint32_t> tris;
    unit_sphere(&rows, &tris);
    auto vb = upload_buffer(context, rows.data(), rows.size() * 4, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
    auto ib = upload_buffer(context, tris.data(), tris.size() * 4, VK_BUFFER_USAGE_INDEX_BUFFER_BIT);
    if (!vb || !ib) return std::fprintf(stderr, "facesculpt-studio: sphere buffers\n"), 1;
    sphere.vertices = std::move(*vb);
    sphere.indices = std::move(*ib);
    sphere.count = uint32_t(tris.size());
  }
  std::vector<Vec3> face_now;      // the current face, and its BVH for picking
  std::unique_ptr<TriangleBvh> bvh, jaw_bvh;  // the jaw as drawn (beside the face), for dragging it
  // Writes {position, normal} rows into a mesh's vertex buffer, reusing it when the size fits
  // (frames wait for their fence, so nothing reads it meanwhile).
  auto write_vertices = [&](GpuMesh* mesh, const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F) -> Status {
    const auto rows = vertex_rows(V, vertex_normals(V, F));
    const size_t bytes = rows.size() * 4;
    if (mesh->vertices.handle() && mesh->vertices.size() >= bytes) {
      std::memcpy(mesh->vertices.mapped(), rows.data(), bytes);
      return Ok{};
    }
    auto buf = upload_buffer(context, rows.data(), bytes, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
    if (!buf) return fail(buf.error());
    mesh->vertices = std::move(*buf);
    return Ok{};
  };
  const auto skull_polygons = polygons(editor.model().skull.triangles), jaw_polygons = polygons(editor.model().jaw.triangles);
  BoneState shown_bones;  // what the bone buffers hold
  // After an edit: the picking BVHs, the bones when they moved, and the face: re-blended on
  // the device after an op that changed it without a solve (a solve leaves the blend in the
  // face buffer already), uploaded on the cpu backend.
  auto refresh = [&](bool solved) -> Status {
    face_now = editor.face();
    bvh = std::make_unique<TriangleBvh>(face_now, face_tris);
    const BoneState& b = editor.bones();
    if (b.skull != shown_bones.skull || b.jaw != shown_bones.jaw) {
      if (auto st = write_vertices(&skull, b.skull, skull_polygons); !st) return st;
      if (auto st = write_vertices(&jaw, b.jaw, jaw_polygons); !st) return st;
      std::vector<Vec3> jaw_drawn = b.jaw;
      for (Vec3& v : jaw_drawn) v.x() += kBonesBeside;
      jaw_bvh = std::make_unique<TriangleBvh>(jaw_drawn, editor.model().jaw.triangles);
      shown_bones = b;
    }
    if (vulkan) return solved ? Status(Ok{}) : vulkan->show(editor.params());
    return write_vertices(&face, face_now, editor.model().faces);
  };
  if (auto st = refresh(false); !st) return std::fprintf(stderr, "facesculpt-studio: %s\n", st.error().c_str()), 1;

  // The session's ops, then the script, through the same editor (each op then refreshes the
  // view, as a UI action would).
  const cli::OpRunner runner(editor.model());
  OpReport last;
  for (size_t i = 0; i < prior.size(); ++i)
    if (auto r = runner.apply(i, prior[i], &editor); !r)
      return std::fprintf(stderr, "facesculpt-studio: session: %s\n", r.error().c_str()), 1;
  if (auto st = refresh(false); !st) return std::fprintf(stderr, "facesculpt-studio: %s\n", st.error().c_str()), 1;
  for (size_t i = 0; i < ops.size(); ++i) {
    session.ops.push_back(ops[i]);
    auto r = runner.apply(i, ops[i], &editor);
    if (!r) return std::fprintf(stderr, "facesculpt-studio: script: %s\n", r.error().c_str()), 1;
    if (r->solved) last = *r;
    if (auto st = refresh(r->solved); !st) return std::fprintf(stderr, "facesculpt-studio: %s\n", st.error().c_str()), 1;
  }

  double yaw = 0, pitch = 0, distance = 1000;
  Vec3 pan = Vec3::Zero();
  bool drag_2d = false;  // a drag pulls the vertex's projection (it may slide along its ray)
  View view = camera_view(editor.model(), R.width(), R.height(), yaw, pitch, distance);
  std::vector<double> frame_ms;
  float inner = 15, outer = 40;
  int picked = -1, hover = -1;
  bool dragging = false;
  double press_x = 0, press_y = 0, last_x = 0, last_y = 0, press_depth = 0;
  Vec3 drag_target = Vec3::Zero();
  bool jaw_drag = false;  // dragging the jaw in the bone view moves it (applied on release)
  Vec3 jaw_grab = Vec3::Zero();
  bool keys[512] = {};
  // An edit from the UI: applied, then the view refreshed; errors go to the panel.
  std::string ui_error;
  char session_path[256] = "studio.session", export_path[256] = "studio.glb";
  std::string active_slider;  // the slider being dragged (its gesture continues)
  auto act = [&](Result<OpReport> r, nlohmann::json op = nullptr) {
    if (r && !op.is_null()) session.ops.push_back(op);
    if (!r) {
      ui_error = r.error();
      return;
    }
    ui_error.clear();
    if (r->solved) last = *r;
    if (auto st = refresh(r->solved); !st) ui_error = st.error();
  };
  const long want = *frames;
  for (long f = 0; window ? !glfwWindowShouldClose(window) && (!args->has("frames") || f < want) : f < std::max<long>(want, 1); ++f) {
    const auto t0 = std::chrono::steady_clock::now();
    if (window) {
      glfwPollEvents();
      if (args->flag("exercise-window")) {  // for the tests: resize, minimize, restore
        if (f == 2) glfwSetWindowSize(window, 900, 600);
        if (f == 4) glfwIconifyWindow(window);
        if (f == 6) glfwRestoreWindow(window);
      }
      int fw = 0, fh = 0;
      glfwGetFramebufferSize(window, &fw, &fh);
      if (fw == 0 || fh == 0) {  // minimized: nothing to draw
        glfwWaitEventsTimeout(0.05);
        continue;
      }
      if (fw != R.width() || fh != R.height() || fw != swapchain->width() || fh != swapchain->height()) {
        if (auto st = R.resize(fw, fh); !st) return std::fprintf(stderr, "facesculpt-studio: %s\n", st.error().c_str()), 1;
        if (auto st = swapchain->recreate(fw, fh); !st) return std::fprintf(stderr, "facesculpt-studio: %s\n", st.error().c_str()), 1;
      }
      ImGui_ImplGlfw_NewFrame();
    } else {
      io.DisplaySize = ImVec2(float(R.width()), float(R.height()));
    }
    view = camera_view(editor.model(), R.width(), R.height(), yaw, pitch, distance, pan);
    io.DeltaTime = 1.0f / 60;
    ImGui_ImplVulkan_NewFrame();
    ImGui::NewFrame();
    ImGui::SetNextWindowPos(ImVec2(0, 0));
    ImGui::SetNextWindowSize(ImVec2(float(kPanelWidth), float(R.height())));
    ImGui::Begin("facesculpt", nullptr, ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
    ImGui::Text("backend: %s%s%s", backend.c_str(), vulkan ? " on " : "", vulkan ? context->device_name().c_str() : "");
    ImGui::TextWrapped("%s", path.c_str());
    ImGui::Text("last solve: %.1f ms, %d GN / %d CG iterations", last.solve_ms, last.gn_iterations, last.pcg_iterations);
    ImGui::Text("frame: %.1f ms", frame_ms.empty() ? 0.0 : frame_ms.back());
    if (!ui_error.empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.3f, 1), "%s", ui_error.c_str());
    ImGui::Separator();
    int mode = int(editor.mode());
    bool mode_changed = ImGui::RadioButton("direct", &mode, 0);
    ImGui::SameLine();
    mode_changed |= ImGui::RadioButton("semantic", &mode, 1);
    ImGui::SameLine();
    mode_changed |= ImGui::RadioButton("anatomical", &mode, 2);
    if (mode_changed) act(editor.set_mode(EditMode(mode)), {{"op", "mode"}, {"mode", mode_name(EditMode(mode))}});
    ImGui::Separator();
    ImGui::Text("Semantic (relative to the baked face)");
    for (const SemanticDirection& s : editor.model().semantics) {
      float v = float(editor.slider(s.name));
      const float span = float(s.hi - s.lo);
      // While the slider moves: re-solved each frame with 2 iterations (one undo step for the
      // gesture); on release, to convergence.
      const std::string key = "semantic:" + s.name;
      if (ImGui::SliderFloat(s.name.c_str(), &v, -span, span, s.unit == "fraction" ? "%.2f" : "%.1f")) {
        act(active_slider == key ? editor.semantic_move(s.name, v, 2) : editor.semantic(s.name, v, std::nullopt));
        active_slider = key;
      }
      if (ImGui::IsItemDeactivatedAfterEdit()) {
        act(editor.semantic_move(s.name, v, 30), {{"op", "semantic"}, {"feature", s.name}, {"value", v}});
        active_slider.clear();
      }
    }
    ImGui::Text("Bones (standard deviations)");
    for (int b = 0; b < 2; ++b)
      for (int k = 0; k < 3; ++k) {
        float v = float(editor.bone_coefficient(b, k));
        const std::string label = std::string(b == 0 ? "skull" : "jaw") + " pc " + std::to_string(k);
        const std::string key = "bone:" + label;
        if (ImGui::SliderFloat(label.c_str(), &v, -3, 3, "%.2f")) {
          act(active_slider == key ? editor.bone_pc_move(b, k, v, 2) : editor.bone_pc(b, k, v));
          active_slider = key;
        }
        if (ImGui::IsItemDeactivatedAfterEdit()) {
          act(editor.bone_pc_move(b, k, v, 30), {{"op", "bone"}, {"bone", b == 0 ? "skull" : "jaw"}, {"pc", k}, {"value", v}});
          active_slider.clear();
        }
      }
    ImGui::Separator();
    ImGui::SliderFloat("inner (mm)", &inner, 1, 60);
    ImGui::SliderFloat("outer (mm)", &outer, 2, 120);
    outer = std::max(outer, inner + 1);
    bool symmetry = editor.symmetry();
    if (ImGui::Checkbox("symmetry", &symmetry)) act(editor.set_symmetry(symmetry), {{"op", "symmetry"}, {"on", symmetry}});
    ImGui::SameLine();
    ImGui::Checkbox("2D drag", &drag_2d);
    if (ImGui::Button("bake")) act(editor.bake(), {{"op", "bake"}});
    ImGui::SameLine();
    if (ImGui::Button("undo")) act(editor.undo(), {{"op", "undo"}});
    ImGui::SameLine();
    if (ImGui::Button("redo")) act(editor.redo(), {{"op", "redo"}});
    ImGui::SameLine();
    if (ImGui::Button("random")) act(editor.random_face(uint64_t(f) + 1, 1.0), {{"op", "random"}, {"seed", f + 1}, {"scale", 1}});
    ImGui::Separator();
    ImGui::InputText("##session", session_path, sizeof session_path);
    ImGui::SameLine();
    if (ImGui::Button("open")) {
      // Back to the model's mean face (undo everything), then the session's ops.
      auto s = cli::read_session(session_path, model_id);
      if (!s) {
        ui_error = s.error();
      } else {
        while (editor.undo()) {
        }
        session = *s;
        session.ops = nlohmann::json::array();
        ui_error = std::string("opened ") + session_path;
        for (size_t i = 0; i < s->ops.size(); ++i) {
          auto r = runner.apply(i, s->ops[i], &editor);
          if (!r) {
            ui_error = r.error();
            break;
          }
          session.ops.push_back(s->ops[i]);
        }
        if (auto st = refresh(false); !st) ui_error = st.error();
      }
    }
    ImGui::SameLine();
    if (ImGui::Button("save session")) {
      session.face = cli::face_hash(editor.face());
      auto st = cli::write_session(session_path, model_id, session, backend);
      ui_error = st ? std::string("saved ") + session_path : st.error();
    }
    ImGui::InputText("##export", export_path, sizeof export_path);
    ImGui::SameLine();
    if (ImGui::Button("export")) {
      auto st = export_head(export_path, {editor.face(), editor.model().faces, editor.bones(), &editor.model().skull,
                                          &editor.model().jaw});
      ui_error = st ? std::string("exported ") + export_path : st.error();
    }
    ImGui::Separator();
    ImGui::TextWrapped("Keys: Ctrl+Z undo, Ctrl+Shift+Z redo, B bake, S symmetry. Left-drag on the skin drags it "
                       "(the blue spheres: the region of influence, sized by the wheel; '2D drag': along the view "
                       "ray, on release); right-drag turns the view, middle-drag pans, Ctrl+wheel zooms.");
    ImGui::Text("frame %ld", f);
    ImGui::End();
    {  // the frame- and solve-time overlay in the 3D view's corner
      char overlay[160];
      std::snprintf(overlay, sizeof overlay, "frame %.1f ms   solve %.1f ms (%d GN its)",
                    frame_ms.empty() ? 0.0 : frame_ms.back(), last.solve_ms, last.gn_iterations);
      ImGui::GetForegroundDrawList()->AddText(ImVec2(float(kPanelWidth + 12), 10), IM_COL32(230, 230, 230, 255), overlay);
    }
    ImGui::Render();
    if (window && !io.WantCaptureKeyboard) {  // shortcuts, on key press
      auto pressed = [&](int key) {
        const bool down = glfwGetKey(window, key) == GLFW_PRESS, edge = down && !keys[key];
        keys[key] = down;
        return edge;
      };
      const bool ctrl = glfwGetKey(window, GLFW_KEY_LEFT_CONTROL) == GLFW_PRESS || glfwGetKey(window, GLFW_KEY_RIGHT_CONTROL) == GLFW_PRESS;
      const bool shift = glfwGetKey(window, GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS || glfwGetKey(window, GLFW_KEY_RIGHT_SHIFT) == GLFW_PRESS;
      if (pressed(GLFW_KEY_Z) && ctrl) act(shift ? editor.redo() : editor.undo(), {{"op", shift ? "redo" : "undo"}});
      if (pressed(GLFW_KEY_B)) act(editor.bake(), {{"op", "bake"}});
      if (pressed(GLFW_KEY_S)) {
        const bool on = !editor.symmetry();
        act(editor.set_symmetry(on), {{"op", "symmetry"}, {"on", on}});
      }
    }
    if (window && !io.WantCaptureMouse) {  // the 3D view: drag on the skin, orbit, region size
      double x, y;
      glfwGetCursorPos(window, &x, &y);
      hover = pick(view, face_now, face_tris, *bvh, x, y);
      // The point under the cursor at clip depth `depth`.
      auto cursor_at = [&](double depth) {
        const Eigen::Vector2d ndc = pixels_to_ndc(view, {x - kPanelWidth, y});
        const Eigen::Vector4d q = view_projection(view).inverse() * Eigen::Vector4d(ndc.x(), ndc.y(), depth, 1);
        return Vec3(q.head<3>() / q.w());
      };
      if (ImGui::IsMouseClicked(0)) {
        picked = hover;
        press_x = x, press_y = y;
        dragging = false;
        jaw_drag = false;
        if (picked < 0 && x >= kPanelWidth) {  // not the skin: the jaw in the bone view?
          const Eigen::Matrix4d inv = view_projection(view).inverse();
          const Eigen::Vector2d ndc = pixels_to_ndc(view, {x - kPanelWidth, y});
          Eigen::Vector4d a = inv * Eigen::Vector4d(ndc.x(), ndc.y(), -1, 1), b = inv * Eigen::Vector4d(ndc.x(), ndc.y(), 1, 1);
          const Vec3 o = a.head<3>() / a.w(), d = (b.head<3>() / b.w() - o).normalized();
          int t = -1;
          const double hit = jaw_bvh->first_hit(o, d, 0, &t);
          if (t >= 0 && std::isfinite(hit)) {
            jaw_drag = true;
            jaw_grab = o + hit * d;
            const Eigen::Vector4d h = view_projection(view) * jaw_grab.homogeneous();
            press_depth = h.z() / h.w();
          }
        }
        if (picked >= 0) {
          const Eigen::Vector4d h = view_projection(view) * face_now[picked].homogeneous();
          press_depth = h.z() / h.w();
        }
      }
      if (ImGui::IsMouseDown(0) && picked >= 0 && !drag_2d && (dragging || std::hypot(x - press_x, y - press_y) > 2)) {
        // The target: the cursor at the picked vertex's depth. A gesture is one undo step,
        // solved a little each frame (warm-started) so that the window stays responsive, and
        // converging while the mouse is still.
        const Eigen::Vector2d ndc = pixels_to_ndc(view, {x - kPanelWidth, y});
        const Eigen::Vector4d q = view_projection(view).inverse() * Eigen::Vector4d(ndc.x(), ndc.y(), press_depth, 1);
        drag_target = q.head<3>() / q.w();
        act(dragging ? editor.drag_move(picked, drag_target, 2) : editor.drag(picked, drag_target, inner, outer));
        dragging = true;
      }
      if (ImGui::IsMouseReleased(0) && jaw_drag) {
        // The jaw follows the cursor in the view plane at the grabbed point's depth.
        const Vec3 t = editor.jaw_translate() + (cursor_at(press_depth) - jaw_grab);
        const Vec3 r = editor.jaw_rotate_deg();
        if (std::hypot(x - press_x, y - press_y) > 2)
          act(editor.move_jaw(t, r), {{"op", "bone_move"}, {"bone", "jaw"}, {"translate", {t.x(), t.y(), t.z()}},
                                      {"rotate_deg", {r.x(), r.y(), r.z()}}});
        jaw_drag = false;
      }
      if (ImGui::IsMouseReleased(0) && drag_2d && picked >= 0 && std::hypot(x - press_x, y - press_y) > 2) {
        // A 2D drag: the vertex's projection to the release pixel, solved on release.
        const Eigen::Vector2d px(x - kPanelWidth, y);
        act(editor.drag2d(picked, view, px, inner, outer),
            {{"op", "drag2d"}, {"vertex", picked},
             {"view", {{"eye", {view.eye.x(), view.eye.y(), view.eye.z()}}, {"target", {view.target.x(), view.target.y(), view.target.z()}},
                       {"up", {view.up.x(), view.up.y(), view.up.z()}}, {"fov_deg", view.fov_deg}, {"width", view.width}, {"height", view.height}}},
             {"to_px", {px.x(), px.y()}}, {"inner", inner}, {"outer", outer}});
        picked = -1;
      }
      if (ImGui::IsMouseReleased(0)) {
        // One op in the session for the gesture: its vertex, final target and region.
        if (dragging)
          act(editor.drag_move(picked, drag_target, 30),
              {{"op", "drag"}, {"vertex", picked}, {"to", {drag_target.x(), drag_target.y(), drag_target.z()}},
               {"inner", inner}, {"outer", outer}});
        picked = -1;
        dragging = false;
      }
      if (ImGui::IsMouseDown(2)) {  // pan in the view plane, about 1 mm per pixel at arm's length
        const Vec3 f = (view.target - view.eye).normalized(), r = f.cross(view.up).normalized(), u = r.cross(f);
        pan += (distance / 1000) * (-(x - last_x) * r + (y - last_y) * u);
      }
      if (ImGui::IsMouseDown(1)) {
        yaw -= 0.005 * (x - last_x);
        pitch = std::clamp(pitch + 0.005 * (y - last_y), -1.4, 1.4);
      }
      if (io.MouseWheel != 0) {
        if (io.KeyCtrl) distance = std::clamp(distance * std::pow(0.9, io.MouseWheel), 200.0, 4000.0);
        else {
          const float k = float(std::pow(1.1, io.MouseWheel));
          inner = std::clamp(inner * k, 1.0f, 60.0f);
          outer = std::clamp(outer * k, inner + 1, 120.0f);
        }
      }
      last_x = x, last_y = y;
    }
    VkCommandBuffer cmd = R.frame_command_buffer();
    vkResetCommandBuffer(cmd, 0);
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    vkBeginCommandBuffer(cmd, &bi);
    std::vector<MeshDraw> draws(3);
    draws[0] = {vulkan ? vulkan->face_buffer() : face.vertices.handle(), face.indices.handle(), face.count, {0.86f, 0.70f, 0.62f, 1}, {0, 0, 0}, 1, false};
    draws[1] = {skull.vertices.handle(), skull.indices.handle(), skull.count, {0.90f, 0.88f, 0.80f, 1}, {float(kBonesBeside), 0, 0}, 1, false};
    draws[2] = {jaw.vertices.handle(), jaw.indices.handle(), jaw.count, {0.82f, 0.80f, 0.72f, 1}, {float(kBonesBeside), 0, 0}, 1, false};
    // The region of influence around the vertex under the cursor (or being dragged).
    const int centre = dragging ? picked : hover;
    if (window && centre >= 0 && editor.mode() == EditMode::kDirect) {
      const Vec3 c = face_now[centre];
      for (auto [r, a] : {std::pair{inner, 0.28f}, std::pair{outer, 0.12f}})
        draws.push_back({sphere.vertices.handle(), sphere.indices.handle(), sphere.count, {0.35f, 0.6f, 1.0f, a},
                         {float(c.x()), float(c.y()), float(c.z())}, r, true});
    }
    const VkRect2D vp{{kPanelWidth, 0}, {uint32_t(std::max(0, R.width() - kPanelWidth)), uint32_t(R.height())}};
    if (auto st = R.draw(draws, view_projection(view), (view.eye - view.target).normalized(), vp, ImGui::GetDrawData(), cmd); !st)
      return std::fprintf(stderr, "facesculpt-studio: %s\n", st.error().c_str()), 1;
    if (window) {
      auto ok = swapchain->present(cmd, R.color_image(), R.width(), R.height(), present_fence);
      if (!ok) return std::fprintf(stderr, "facesculpt-studio: %s\n", ok.error().c_str()), 1;
      if (!*ok) {
        int fw = 0, fh = 0;
        glfwGetFramebufferSize(window, &fw, &fh);
        if (fw > 0 && fh > 0)
          if (auto st = swapchain->recreate(fw, fh); !st) return std::fprintf(stderr, "facesculpt-studio: %s\n", st.error().c_str()), 1;
      }
    } else {
      vkEndCommandBuffer(cmd);
      if (auto st = R.submit(cmd); !st) return std::fprintf(stderr, "facesculpt-studio: %s\n", st.error().c_str()), 1;
    }
    frame_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }

  int status = 0;
  if (args->has("save")) {
    session.face = cli::face_hash(editor.face());
    if (auto st = cli::write_session(args->get("save"), model_id, session, backend); !st)
      return std::fprintf(stderr, "facesculpt-studio: %s\n", st.error().c_str()), 1;
  }
  if (args->has("pick"))
    std::printf("{\"pick\": [%g, %g], \"vertex\": %d}\n", pick_x, pick_y, pick(view, face_now, face_tris, *bvh, pick_x, pick_y));
  if (args->has("project")) {
    auto v = args->get_int("project", 0, long(editor.model().mean_face.size()) - 1);
    if (!v) return std::fprintf(stderr, "%s\n", v.error().c_str()), 2;
    const Eigen::Vector2d px = project_to_pixels(view, editor.face()[*v]);
    std::printf("{\"vertex\": %ld, \"pixel\": [%.2f, %.2f]}\n", *v, px.x() + kPanelWidth, px.y());
  }
  if (args->has("frames")) {
    std::vector<double> s = frame_ms;
    std::sort(s.begin(), s.end());
    std::printf("{\"frames\": %zu, \"frame_ms_median\": %.3f, \"frame_ms_max\": %.3f, \"solve_ms_last\": %.3f, \"backend\": \"%s\"}\n",
                frame_ms.size(), s[s.size() / 2], s.back(), last.solve_ms, backend.c_str());
  }
  if (args->has("screenshot")) {
    auto img = R.read_pixels();
    if (!img) return std::fprintf(stderr, "facesculpt-studio: %s\n", img.error().c_str()), 1;
    if (auto st = write_png(args->get("screenshot"), *img); !st)
      return std::fprintf(stderr, "facesculpt-studio: %s\n", st.error().c_str()), 1;
  }
  vkDeviceWaitIdle(context->device());
  ImGui_ImplVulkan_Shutdown();
  if (window) ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  vkDestroyDescriptorPool(context->device(), ui_pool, nullptr);
  if (window) {
    swapchain.reset();
    vkDestroyFence(context->device(), present_fence, nullptr);
    vkDestroySurfaceKHR(context->instance(), surface, nullptr);
    glfwDestroyWindow(window);
    glfwTerminate();
  }
  if (co.validation && context->validation_messages() > 0) {
    std::fprintf(stderr, "facesculpt-studio: %d validation messages\n", context->validation_messages());
    status = 1;
  }
  return status;
}

}  // namespace
}  // namespace facesculpt

int main(int argc, char** argv) { return facesculpt::run(argc, argv); }
