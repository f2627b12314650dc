// Sessions and scripts (docs/design.md#formats, docs/script.md): the model's identity and the
// log of every op so far (undo and redo included), saved and reopened without loss, and
// replayed through an Editor. The one replay the CLI, the studio and bindings share.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "editor/edit_op.h"
#include "editor/editor.h"

namespace facesculpt {

std::string model_identity(const std::string& model_path);  // FNV-1a 64 of the file's bytes, hex
std::string face_hash(const std::vector<Vec3>& face);       // FNV-1a 64 of the coordinates' bytes, hex

struct Session {
  std::string model;    // model_identity of the model file it was made with
  uint64_t seed = 1;    // the Editor's seed (its random holds)
  std::string backend;  // the solver that made it, informative ("cpu", "vulkan")
  std::string face;     // face_hash when saved: tells whether a replay reproduced it bit for bit
  std::vector<EditOp> ops;
};

// A version-1 session, from a session file or from the character code of a glTF or GLB that
// facesculpt exported (docs/design.md#export: asset.extras.facesculpt); refuses one made with
// another model than `model_id`, and checks every op against `model`. Errors start
// "session PATH".
Result<Session> read_session(const std::string& path, const Model& model, const std::string& model_id);
// Written whole or not at all (a temporary file, then a rename).
Status write_session(const std::string& path, const Session& session);

// The JSON of a session file, and back (checked as read_session checks a file).
nlohmann::json session_to_json(const Session& session);
Result<Session> session_from_json(const nlohmann::json& j, const Model& model, const std::string& model_id,
                                  const std::string& where);

// The character code a glTF carries in asset.extras.facesculpt: the session that made the face
// (version 1), and the sliders' values for a reader that does not replay it.
nlohmann::json character_code(const Session& session, const Editor& editor);

// The ops of a script file {"version": 1, "ops": [...]}, every one checked against `model`
// before any runs. Errors start "script PATH: ".
Result<std::vector<EditOp>> read_script(const std::string& path, const Model& model);

// Applies op number `index` of a script or session, a whole gesture; an error reads
// "op INDEX (NAME): ...".
Result<OpReport> apply_numbered(Editor* editor, const EditOp& op, size_t index);
// Applies `ops` in order, each a whole gesture; stops at the first that fails (as apply_numbered). Reports per op, when
// asked.
Status replay(Editor* editor, const std::vector<EditOp>& ops, std::vector<OpReport>* reports = nullptr);

// Back to the mean face with the session's seed, then its ops. A session that fails to replay
// halfway leaves the work that was open: the editor's seed and log are replayed back. Reports
// per op, when asked (of the session's ops, and of the replay back when it failed).
Status open_session(Editor* editor, const Session& session, std::vector<OpReport>* reports = nullptr);

// The session of an editor now: its seed and log, the face's hash.
Session session_of(const Editor& editor, const std::string& model_id, const std::string& backend);

}  // namespace facesculpt
