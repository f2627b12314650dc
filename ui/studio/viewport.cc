#include "viewport.h"

#include <algorithm>
#include <cmath>

namespace facesculpt {
namespace {

constexpr double kSlopPx = 2;  // a press that moves less is a click, not a drag

void wheel(const InputEvent& e, Camera* camera, DragTool* tool) {
  if (e.ctrl) {  // zoom
    camera->distance = std::clamp(camera->distance * std::pow(0.9, e.wheel), 200.0, 4000.0);
    return;
  }
  const double k = std::pow(1.1, e.wheel);  // both radii together, so the falloff keeps its shape
  tool->inner = std::clamp(tool->inner * k, 1.0, 60.0);
  tool->outer = std::clamp(tool->outer * k, tool->inner + 1, 120.0);
}

// The face vertex under window pixel `px`, or -1.
int pick_face(const Scene& scene, const Eigen::Vector2d& px) {
  if (!scene.targets) return -1;
  const std::vector<Vec3>* X = scene.targets->face();
  const TriangleBvh* bvh = scene.targets->face_bvh();
  return X && bvh ? pick_vertex(scene.view, *X, *bvh, px) : -1;
}

}  // namespace

bool reaches_view(const InputEvent& e, bool ui_wants_mouse, bool ui_wants_keyboard) {
  switch (e.kind) {
    case InputEvent::Kind::kRelease: return true;
    case InputEvent::Kind::kKey: return !ui_wants_keyboard;
    default: return !ui_wants_mouse;
  }
}

std::vector<Action> Viewport::handle(const InputEvent& e, const Scene& scene, Camera* camera, DragTool* tool) {
  switch (e.kind) {
    case InputEvent::Kind::kPress: return press(e, scene);
    case InputEvent::Kind::kMove: return move(e.pos, scene, camera, *tool);
    case InputEvent::Kind::kRelease: return release(e, scene, camera, *tool);
    case InputEvent::Kind::kWheel: wheel(e, camera, tool); return {};
    case InputEvent::Kind::kKey: return key(e, scene);
  }
  return {};
}

bool Viewport::beyond_slop(const Eigen::Vector2d& pos) const { return (pos - s_.press_pos).norm() > kSlopPx; }

// A left press picks what the drag will move: a skin vertex, else the jaw in the bone view.
std::vector<Action> Viewport::press(const InputEvent& e, const Scene& scene) {
  s_.cursor = e.pos;
  s_.down[int(e.button)] = true;
  if (e.button != Button::kLeft) return {};
  s_.press_pos = e.pos;
  s_.begun = s_.jaw = false;
  s_.vertex = pick_face(scene, e.pos);
  if (s_.vertex >= 0) {
    s_.depth = ndc_depth(scene.view, (*scene.targets->face())[s_.vertex]);
    return {};
  }
  const TriangleBvh* jaw = scene.targets ? scene.targets->jaw_bvh() : nullptr;
  if (!jaw) return {};
  if (auto hit = hit_under(scene.view, *jaw, e.pos)) {
    s_.jaw = true;
    s_.grab = *hit;
    s_.depth = ndc_depth(scene.view, *hit);
  }
  return {};
}

// Right-drag turns the view about its target; middle-drag pans, about 1 mm a pixel at arm's length.
void Viewport::orbit_and_pan(const Eigen::Vector2d& pos, const View& view, Camera* camera) const {
  if (!s_.cursor) return;
  const Eigen::Vector2d d = pos - *s_.cursor;
  if (s_.down[int(Button::kMiddle)]) {
    const Vec3 f = (view.target - view.eye).normalized(), r = f.cross(view.up).normalized(), u = r.cross(f);
    camera->pan += (camera->distance / 1000) * (-d.x() * r + d.y() * u);
  }
  if (s_.down[int(Button::kRight)]) {
    camera->yaw -= 0.005 * d.x();
    camera->pitch = std::clamp(camera->pitch + 0.005 * d.y(), -1.4, 1.4);
  }
}

// A skin drag targets the point under the cursor at the pressed vertex's depth; it begins once
// the cursor leaves the slop (docs/studio.md: one undo step per gesture).
std::vector<Action> Viewport::move(const Eigen::Vector2d& pos, const Scene& scene, Camera* camera,
                                   const DragTool& tool) {
  orbit_and_pan(pos, scene.view, camera);
  s_.cursor = pos;
  if (!s_.down[int(Button::kLeft)] || s_.vertex < 0 || tool.two_d || !(s_.begun || beyond_slop(pos))) return {};
  const Vec3 to = unproject(scene.view, view_pixel(pos), s_.depth);
  s_.drag.to = to;
  if (s_.begun) return {};  // frame() sends the move: one solve a frame however many events came
  s_.drag = ops::Drag{PointRef{s_.vertex, std::nullopt, std::nullopt}, to, std::nullopt, tool.inner, tool.outer};
  s_.begun = s_.begun_this_frame = true;
  return {EditRequest{s_.drag, Gesture::kBegin}};
}

// The release ends what the press began: the skin drag at its final target, a 2D drag or a jaw
// move (applied whole, on release).
std::vector<Action> Viewport::release(const InputEvent& e, const Scene& scene, Camera* camera, const DragTool& tool) {
  std::vector<Action> out = move(e.pos, scene, camera, tool);
  s_.down[int(e.button)] = false;
  if (e.button != Button::kLeft) return out;
  const bool moved = beyond_slop(e.pos);
  if (s_.begun) {
    out.push_back(EditRequest{s_.drag, Gesture::kEnd});
  } else if (s_.vertex >= 0 && tool.two_d && moved) {
    out.push_back(EditRequest{ops::Drag2d{PointRef{s_.vertex, std::nullopt, std::nullopt}, scene.view,
                                          view_pixel(e.pos), tool.inner, tool.outer}});
  } else if (s_.jaw && moved) {
    const Vec3 t = scene.jaw_translate + (unproject(scene.view, view_pixel(e.pos), s_.depth) - s_.grab);
    out.push_back(EditRequest{ops::BoneMove{t, scene.jaw_rotate_deg}});
  }
  s_.vertex = -1;
  s_.jaw = s_.begun = s_.begun_this_frame = false;
  return out;
}

std::vector<Action> Viewport::key(const InputEvent& e, const Scene& scene) {
  switch (e.key) {
    case Key::kZ:
      if (!e.ctrl) return {};
      // An undo or redo ends the editor's gesture: the drag under way, if any, is dropped.
      s_.vertex = -1;
      s_.jaw = s_.begun = s_.begun_this_frame = false;
      if (e.shift) return {EditRequest{ops::Redo{}}};
      return {EditRequest{ops::Undo{}}};
    case Key::kB: return {EditRequest{ops::Bake{}}};
    case Key::kS: return {EditRequest{ops::Symmetry{!scene.symmetry}}};
    case Key::kQ: return e.ctrl ? std::vector<Action>{Quit{}} : std::vector<Action>{};
    case Key::kEscape: return {Quit{}};
    case Key::kOther: return {};
  }
  return {};
}

std::optional<EditRequest> Viewport::frame() {
  const bool solved = s_.begun_this_frame;
  s_.begun_this_frame = false;
  if (!s_.begun || solved) return std::nullopt;
  return EditRequest{s_.drag, Gesture::kMove};
}

int Viewport::focus(const Scene& scene) const {
  if (s_.begun) return s_.vertex;
  if (!s_.cursor) return -1;
  return pick_face(scene, *s_.cursor);
}

}  // namespace facesculpt
