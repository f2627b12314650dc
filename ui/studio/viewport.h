// The 3D view's input controller (docs/studio.md#structure): input events, as plain values, in;
// edits (with their Gesture) and view changes out. It knows nothing of GLFW or ImGui, so tests
// drive it with synthetic events; App turns the window's callbacks into these events.
//
//   Viewport vp;
//   for (const InputEvent& e : events) apply(vp.handle(e, scene, &camera, &tool));
//   if (auto move = vp.frame()) apply(*move);   // once a frame: the drag under way moves on
#pragma once

#include <optional>
#include <vector>

#include "actions.h"
#include "camera.h"

namespace facesculpt {

enum class Button { kLeft, kRight, kMiddle };
enum class Key { kOther, kZ, kB, kS, kQ, kEscape };

struct InputEvent {
  enum class Kind { kPress, kMove, kRelease, kWheel, kKey };
  Kind kind = Kind::kMove;
  Button button = Button::kLeft;                  // press, release
  Eigen::Vector2d pos = Eigen::Vector2d::Zero();  // window pixels: press, move, release
  double wheel = 0;                               // notches, positive away from the user
  Key key = Key::kOther;                          // a key going down
  bool ctrl = false, shift = false;               // wheel, key

  static InputEvent press(Button b, Eigen::Vector2d p) { return {Kind::kPress, b, p}; }
  static InputEvent move(Eigen::Vector2d p) { return {Kind::kMove, Button::kLeft, p}; }
  static InputEvent release(Button b, Eigen::Vector2d p) { return {Kind::kRelease, b, p}; }
  static InputEvent scroll(double notches, bool ctrl) {
    return {Kind::kWheel, Button::kLeft, {0, 0}, notches, Key::kOther, ctrl};
  }
  static InputEvent key_down(Key k, bool ctrl, bool shift) {
    return {Kind::kKey, Button::kLeft, {0, 0}, 0, k, ctrl, shift};
  }
};

// Whether an event is the 3D view's while ImGui wants the mouse or the keyboard (the cursor on
// the panel, a text box focused). Releases always are: a drag begun in the view ends there.
bool reaches_view(const InputEvent& e, bool ui_wants_mouse, bool ui_wants_keyboard);

// The next drag's region of influence and kind, set in the panel and scaled by the wheel.
struct DragTool {
  double inner = 15, outer = 40;  // mm
  bool two_d = false;             // pull the vertex's projection to the release pixel instead
};

// What the view picks on: the face as drawn and its BVH, the jaw as drawn (beside the face)
// and its BVH (null: the jaw cannot be dragged). Each is brought up to date when a pick first
// needs it after a change, so a gesture's frames, which pick nothing, move no face to the
// host (the studio's SceneMeshes reads the device's face then, and only then). Null when it
// cannot be had.
class PickTargets {
 public:
  virtual ~PickTargets() = default;
  virtual const std::vector<Vec3>* face() = 0;
  virtual const TriangleBvh* face_bvh() = 0;
  virtual const TriangleBvh* jaw_bvh() = 0;
};

// What the view shows now: the view, what it picks on, and the editor state the keys and the
// jaw drag start from.
struct Scene {
  View view;
  PickTargets* targets = nullptr;
  Vec3 jaw_translate = Vec3::Zero(), jaw_rotate_deg = Vec3::Zero();
  bool symmetry = false;
};

// The gesture under way, all of it: a left press on the skin or the jaw, and the buttons held.
struct ViewportState {
  bool down[3] = {false, false, false};   // by Button
  std::optional<Eigen::Vector2d> cursor;  // the last position seen
  Eigen::Vector2d press_pos = Eigen::Vector2d::Zero();
  int vertex = -1;                // the skin vertex pressed on, or -1
  bool jaw = false;               // pressed on the jaw instead
  Vec3 grab = Vec3::Zero();       // the jaw's point under the press
  double depth = 0;               // clip depth of the pressed point: drags move at it
  bool begun = false;             // the skin drag's gesture has begun
  bool begun_this_frame = false;  // since frame() last ran: that frame has solved already
  ops::Drag drag;                 // the gesture's op (its vertex, region), with the latest target
};

class Viewport {
 public:
  // One event: the edits it asks for, in order, and the changes to the view (`camera`) and the
  // drag tool (the wheel scales its region).
  std::vector<Action> handle(const InputEvent& e, const Scene& scene, Camera* camera, DragTool* tool);
  // Once a frame, after its events: the skin drag under way re-solved toward its latest target
  // (a few iterations a frame, warm-started, so it converges while the mouse is still).
  std::optional<EditRequest> frame();
  // The vertex the region spheres centre on: the one dragged, else the one under the cursor, or -1.
  int focus(const Scene& scene) const;
  const ViewportState& state() const { return s_; }

 private:
  std::vector<Action> press(const InputEvent& e, const Scene& scene);
  std::vector<Action> move(const Eigen::Vector2d& pos, const Scene& scene, Camera* camera, const DragTool& tool);
  std::vector<Action> release(const InputEvent& e, const Scene& scene, Camera* camera, const DragTool& tool);
  std::vector<Action> key(const InputEvent& e, const Scene& scene);
  void orbit_and_pan(const Eigen::Vector2d& pos, const View& view, Camera* camera) const;
  bool beyond_slop(const Eigen::Vector2d& pos) const;

  ViewportState s_;
};

}  // namespace facesculpt
