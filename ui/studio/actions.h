// What the studio's controllers (the panel, the 3D view's input) ask for, as values
// (docs/studio.md#structure): edits for the Editor, with how they arrive, and the actions that
// are not edits. One place applies them (workspace.h); the controllers never touch the Editor.
#pragma once

#include <string>
#include <variant>

#include "editor/edit_op.h"
#include "editor/editor.h"

namespace facesculpt {

struct EditRequest {
  EditOp op;
  Gesture gesture = Gesture::kWhole;
};
struct OpenSession {  // back to the mean face, then the session's ops
  std::string path;
};
struct SaveSession {
  std::string path;
};
struct ExportHead {  // the face and bones (.glb/.gltf/.obj)
  std::string path;
};
struct Quit {};  // close the window (the session is saved on the way out with --save)

using Action = std::variant<EditRequest, OpenSession, SaveSession, ExportHead, Quit>;

}  // namespace facesculpt
