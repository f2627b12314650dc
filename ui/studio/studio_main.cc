// facesculpt-studio: the sculpting UI (docs/studio.md). main reads the options, the model and
// what to start from; App is the window and GPU, Workspace the editor and what is drawn of it,
// the Panel and the Viewport turn the user's input into actions; the frame loop joins them.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "../cli/args.h"
#include "app.h"
#include "model/model_io.h"
#include "panel.h"
#include "workspace.h"

namespace facesculpt {
namespace {

using cli::Args;
using cli::Command;

const Command kStudio = {
    "facesculpt-studio",
    "Interactive face sculpting, in a window when there is a display and offscreen otherwise:\n"
    "--script applies a sculpt script (docs/script.md) through the studio's editor, --frames N runs\n"
    "N frames and prints their timings as JSON, --screenshot writes the last frame (UI included)\n"
    "to a PNG, --pick X,Y prints the vertex under that pixel. See docs/studio.md.",
    "[--model MODEL] [--open SESSION] [--script EDITS.json] [--screenshot OUT.png] [--frames N] [--pick X,Y]",
    {{"model", "MODEL", "model file", std::string(FACESCULPT_SOURCE_DIR) + "/build/default.fsm"},
     {"open", "SESSION", "continue a session saved by the studio or facesculpt sculpt", ""},
     {"save", "SESSION", "save the session (every op, the UI's included) when the studio exits", ""},
     {"script", "EDITS.json", "sculpt script applied before the frames", ""},
     {"screenshot", "OUT.png", "write the last frame to a PNG", ""},
     {"expression", "NAME=W,...",
      "preview expressions at weights 0..1 (e.g. jawOpen=1,eyeBlink_L=1); the face is not changed", ""},
     {"frames", "N", "frames to run", "1"},
     {"pick", "X,Y", "print the face vertex under pixel (X, Y)", ""},
     {"project", "VERTEX", "print the pixel where a face vertex is drawn", ""},
     {"width", "W", "window width (pixels)", "1280"},
     {"height", "H", "window height (pixels)", "800"},
     {"backend", "B", "vulkan (falls back to cpu) or cpu", "vulkan"},
     {"validation", "", "enable the Khronos validation layer; any message fails the run", ""},
     {"headless", "", "render offscreen even when a display is present", ""},
     {"body", "",
      "start with the character's whole body shown (the panel's body: whole; by default: neck, the neck and shoulders)",
      ""},
     {"no-body", "",
      "start with the character's body hidden (the panel's body: hidden; the eyes, teeth and tongue stay)", ""},
     {"bones-on-face", "", "start with the skull and jaw see-through on the face (the panel's 'bones on the face')",
      ""},
     {"exercise-window", "", "resize, minimize and restore the window during the frames (for tests)", ""}}};

struct Options {
  std::string model, open, save, script, screenshot, backend, expression;
  std::optional<long> frames;  // --frames given: run that many and print their timings
  std::optional<Eigen::Vector2d> pick;
  std::optional<long> project;
  AppOptions app;
  bool exercise = false;
  bool body = false, no_body = false, bones_on_face = false;
};

Result<Options> parse_options(const Args& args) {
  Options o;
  auto frames = args.get_int("frames", 0, 1000000);
  auto width = args.get_int("width", 64, 8192), height = args.get_int("height", 64, 8192);
  for (const Result<long>* r : {&frames, &width, &height})
    if (!*r) return *r;
  if (args.has("frames")) o.frames = *frames;
  if (args.has("project")) {
    auto v = args.get_int("project", 0, 1L << 30);
    if (!v) return v;
    o.project = *v;
  }
  double x = 0, y = 0;
  if (args.has("pick") && std::sscanf(args.get("pick").c_str(), "%lf,%lf", &x, &y) != 2)
    return fail("facesculpt-studio: --pick wants X,Y");
  if (args.has("pick")) o.pick = Eigen::Vector2d(x, y);
  o.model = args.get("model");
  for (auto [name, value] : {std::pair{"open", &o.open},
                             {"save", &o.save},
                             {"script", &o.script},
                             {"screenshot", &o.screenshot},
                             {"expression", &o.expression}})
    if (args.has(name)) *value = args.get(name);
  o.backend = args.get("backend");
  o.app = {int(*width), int(*height), args.flag("headless"), args.flag("validation")};
  o.exercise = args.flag("exercise-window");
  o.body = args.flag("body");
  o.no_body = args.flag("no-body");
  if (o.body && o.no_body) return fail("--body and --no-body: one of them");
  o.bones_on_face = args.flag("bones-on-face");
  return o;
}

// What the studio starts from, all read and checked before a window opens.
struct Start {
  Model model;
  std::string model_id;
  std::optional<Session> session;
  std::vector<EditOp> script;
};

Result<Start> read_start(const Options& o) {
  auto model = load_model(o.model);
  if (!model) return model;
  Start s{std::move(*model), model_identity(o.model), std::nullopt, {}};
  if (!o.open.empty()) {
    auto session = read_session(o.open, s.model, s.model_id);
    if (!session) return session;
    s.session = std::move(*session);
  }
  if (!o.script.empty()) {
    auto ops = read_script(o.script, s.model);
    if (!ops) return ops;
    s.script = std::move(*ops);
  }
  return s;
}

// --expression NAME=W,...: the preview's weights, one per expression of the model (#E).
Result<std::vector<double>> expression_weights(const std::string& list, const Model& model) {
  std::vector<double> w(model.expressions.size(), 0.0);
  std::stringstream items(list);
  for (std::string item; std::getline(items, item, ',');) {
    const size_t eq = item.find('=');
    const std::string name = item.substr(0, eq);
    char* end = nullptr;
    const double v = eq == std::string::npos ? NAN : std::strtod(item.c_str() + eq + 1, &end);
    if (!(v >= 0 && v <= 1) || (end && *end))
      return fail("--expression: '" + item + "': want NAME=W with W from 0 to 1");
    size_t e = 0;
    while (e < model.expressions.size() && model.expressions[e].name != name) ++e;
    if (e == model.expressions.size()) return fail("--expression: the model has no expression '" + name + "'");
    w[e] = v;
  }
  return w;
}

// A usage error, found only once the model is read.
Status check_project(const Options& o, const Model& model) {
  if (o.project && *o.project >= long(model.mean_face.size()))
    return fail("--project: the model has " + std::to_string(model.mean_face.size()) + " vertices");
  return Ok{};
}

struct Frames {
  std::vector<double> ms;  // per frame drawn
  // Per frame drawn, the bytes the host wrote into and read from the device's buffers (the
  // solver's, the meshes', picking's reads: HostTraffic; ImGui's backend maps its own).
  std::vector<uint64_t> h2d, d2h;
  Camera camera;  // as the user left it
};

PanelInfo panel_info(const Workspace& ws, const Frames& frames, long f) {
  const std::string backend = ws.device_lost() ? "cpu: " + ws.editor().backend_note() : ws.backend().description;
  return {backend,
          ws.backend().vulkan != nullptr && !ws.device_lost(),
          ws.meshes().previewing(),
          ws.last_solve(),
          frames.ms.empty() ? 0.0 : frames.ms.back(),
          ws.message(),
          f};
}

// The frame loop: the panel, then the window's input, each action applied as it comes (so the
// next event sees its result), then the frame drawn and shown.
Result<Frames> run_frames(App& app, Workspace& ws, const Options& o) {
  Frames frames;
  Viewport viewport;
  PanelState panel;
  panel.body = o.body ? 2 : o.no_body ? 0 : 1;
  panel.bones_on_face = o.bones_on_face;
  auto weights = expression_weights(o.expression, ws.editor().model());
  if (!weights) return weights;
  panel.expression_weights = std::move(*weights);
  DragTool tool;
  auto scene = [&] {
    return ws.meshes().scene(camera_view(ws.editor().model(), app.width(), app.height(), frames.camera), ws.editor());
  };
  auto perform = [&](const std::vector<Action>& actions) {
    for (const Action& a : actions)
      if (std::holds_alternative<Quit>(a)) app.close();
      else ws.perform(a);
  };
  for (long f = 0; app.keep_going(f, o.frames); ++f) {
    const auto t0 = std::chrono::steady_clock::now();
    const HostTraffic bytes0 = app.context()->host_traffic();
    auto drawing = app.begin_frame(f, o.exercise);
    if (!drawing) return drawing;
    if (!*drawing) continue;
    perform(draw_panel(ws.editor(), panel_info(ws, frames, f), app.height(), &panel, &tool));
    ws.meshes().set_bones_on_face(panel.bones_on_face);  // before this frame's picks
    for (const InputEvent& e : app.take_events()) perform(viewport.handle(e, scene(), &frames.camera, &tool));
    if (auto move = viewport.frame()) perform({*move});
    if (auto st = ws.meshes().preview(ws.editor(), panel.expression_weights); !st) {
      std::fprintf(stderr, "studio: expression preview: %s\n", st.error().c_str());
      std::fill(panel.expression_weights.begin(), panel.expression_weights.end(), 0.0);
    }
    const Scene now = scene();
    // The region of influence is shown where a drag would use it: in the direct mode.
    const int focus = ws.editor().mode() == EditMode::kDirect ? viewport.focus(now) : -1;
    if (auto st = app.end_frame(ws.meshes().draws(focus, tool, SceneMeshes::Body(panel.body)), now.view); !st)
      return st;
    frames.ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    const HostTraffic bytes1 = app.context()->host_traffic();
    frames.h2d.push_back(bytes1.h2d_bytes - bytes0.h2d_bytes);
    frames.d2h.push_back(bytes1.d2h_bytes - bytes0.d2h_bytes);
  }
  return frames;
}

// What the run was asked to leave behind: the session, the picks, the timings, the screenshot.
Status report(const Options& o, App& app, Workspace& ws, const Frames& frames) {
  if (!o.save.empty())
    if (auto st = ws.save(o.save); !st) return st;
  const View view = camera_view(ws.editor().model(), app.width(), app.height(), frames.camera);
  SceneMeshes& meshes = ws.meshes();
  const std::vector<Vec3>* face = o.pick || o.project ? meshes.face() : nullptr;
  const TriangleBvh* bvh = face ? meshes.face_bvh() : nullptr;
  if ((o.pick || o.project) && !(face && bvh)) return fail(meshes.error());
  if (o.pick)
    std::printf("{\"pick\": [%g, %g], \"vertex\": %d}\n", o.pick->x(), o.pick->y(),
                pick_vertex(view, *face, *bvh, *o.pick));
  if (o.project) {
    const Eigen::Vector2d px = project_to_pixels(view, (*face)[*o.project]);
    std::printf("{\"vertex\": %ld, \"pixel\": [%.2f, %.2f]}\n", *o.project, px.x() + kPanelWidth, px.y());
  }
  if (o.frames) {
    auto sorted = [](auto v) {
      std::sort(v.begin(), v.end());
      return v;
    };
    const auto ms = sorted(frames.ms);
    const auto h2d = sorted(frames.h2d), d2h = sorted(frames.d2h);
    auto median = [](const auto& v) { return v.empty() ? 0.0 : double(v[v.size() / 2]); };
    auto worst = [](const auto& v) { return v.empty() ? 0.0 : double(v.back()); };
    std::printf(
        "{\"frames\": %zu, \"frame_ms_median\": %.3f, \"frame_ms_max\": %.3f, \"h2d_bytes_per_frame_median\": %.0f, "
        "\"h2d_bytes_per_frame_max\": %.0f, \"d2h_bytes_per_frame_median\": %.0f, \"d2h_bytes_per_frame_max\": %.0f, "
        "\"face_reads\": %d, \"solve_ms_last\": %.3f, \"backend\": \"%s\"}\n",
        ms.size(), median(ms), worst(ms), median(h2d), worst(h2d), median(d2h), worst(d2h), ws.meshes().face_reads(),
        ws.last_solve().solve_ms, ws.backend().name.c_str());
  }
  if (o.screenshot.empty()) return Ok{};
  auto img = app.screenshot();
  if (!img) return img;
  return write_png(o.screenshot, *img);
}

Status run(const Options& o, Start start) {
  auto app = App::create(o.app);
  if (!app) return app;
  auto ws = Workspace::create((*app)->context(), std::move(start.model), start.model_id, o.backend);
  if (!ws) return ws;
  if (start.session)
    if (auto st = (*ws)->open(*start.session); !st) return fail("session " + o.open + ": " + st.error());
  if (auto st = (*ws)->replay_ops(start.script); !st) return fail("script " + o.script + ": " + st.error());
  auto frames = run_frames(**app, **ws, o);
  if (!frames) return frames;
  if (auto st = report(o, **app, **ws, *frames); !st) return st;
  ws->reset();  // the solver and the meshes before the window and the device
  return (*app)->finish();
}

}  // namespace
}  // namespace facesculpt

int main(int argc, char** argv) {
  using namespace facesculpt;
  // The one place errors are printed: 2 for usage, 1 for the rest.
  auto failed = [](const std::string& why, int code) {
    return std::fprintf(stderr, "facesculpt-studio: %s\n", why.c_str()), code;
  };
  auto args = cli::Args::parse(kStudio, argc, argv, 1);
  if (!args) return std::fprintf(stderr, "%s\n", args.error().c_str()), 2;
  if (args->help()) return std::printf("%s", cli::help_text(kStudio).c_str()), 0;
  auto options = parse_options(*args);
  if (!options) return std::fprintf(stderr, "%s\n", options.error().c_str()), 2;
  auto start = read_start(*options);
  if (!start) return failed(start.error(), 1);
  if (auto st = check_project(*options, start->model); !st) return failed(st.error(), 2);
  if (auto w = expression_weights(options->expression, start->model); !w) return failed(w.error(), 2);
  if (auto st = run(*options, std::move(*start)); !st) return failed(st.error(), 1);
  return 0;
}
