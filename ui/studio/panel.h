// The studio's panel (docs/studio.md#structure): drawn with Dear ImGui from the editor's state
// each frame, it returns what the user asked for as values (edits with their Gesture, open,
// save, export) and changes nothing itself. What it keeps between frames besides ImGui's own is
// PanelState, passed in.
#pragma once

#include <string>
#include <vector>

#include "actions.h"
#include "viewport.h"

namespace facesculpt {

struct PanelState {
  // The slider whose gesture is under way ("semantic:age", "bone:1:0"), or empty: its first
  // change begins the gesture, later ones move it, the release ends it (one undo step).
  std::string active_slider;
  // The expression preview's weights, #E in 0..1 (docs/studio.md: the panel): shown on the
  // face, never applied to it.
  std::vector<double> expression_weights;
  // The character's body around the face: 0 hidden, 1 the neck and shoulders, 2 the whole body.
  int body = 1;
  bool bones_on_face = false;  // the skull and jaw see-through on the face (off: beside it)
  char session_path[256] = "studio.session";
  char export_path[256] = "studio.glb";
};

// What the panel reports that is not the editor's.
struct PanelInfo {
  std::string backend;          // "cpu", "vulkan (DEVICE)"
  bool face_on_device = false;  // drawn from the solver's buffer, or uploaded
  bool previewing = false;      // an expression preview is drawn (uploaded) instead of the face
  OpReport last_solve;
  double frame_ms = 0;
  std::string message;  // the last action's outcome or error
  long frame = 0;       // the seed of the next random face
};

// The panel at the window's left (kPanelWidth wide, `height` tall), inside an ImGui frame;
// the frame- and solve-time overlay in the 3D view's corner too.
std::vector<Action> draw_panel(const Editor& editor, const PanelInfo& info, int height, PanelState* state,
                               DragTool* tool);

// The shortcut help shown in the panel (docs/studio.md lists the same keys).
extern const char* const kKeyHelp;

}  // namespace facesculpt
