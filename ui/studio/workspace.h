// The one place the studio's actions are applied (docs/studio.md#structure): the Editor, its
// solver backend, and what the 3D view shows of it, refreshed after every change. The session
// is the editor's log: saving writes session_of(editor); opening goes back to the mean face and
// replays; the --open and --script start-up replay the same way.
#pragma once

#include <memory>
#include <string>

#include "actions.h"
#include "editor/session.h"
#include "scene_meshes.h"
#include "solver_backend.h"

namespace facesculpt {

class Workspace {
 public:
  // An editor on `model`, solved by `backend` ("vulkan", falling back to "cpu", on `context`,
  // which must outlive the workspace). `model_id` is the model file's identity, for sessions.
  static Result<std::unique_ptr<Workspace>> create(VulkanContext* context, Model model, std::string model_id,
                                                   const std::string& backend);
  ~Workspace();

  // Applies an action (never Quit, which is the window's); the outcome is in message().
  void perform(const Action& action);
  // Back to the mean face with the session's seed, then its ops.
  Status open(const Session& session);
  // Applies `ops` in order as whole ops; stops at the first that fails.
  Status replay_ops(const std::vector<EditOp>& ops);
  Status save(const std::string& path) const;

  const Editor& editor() const { return *editor_; }
  const SceneMeshes& meshes() const { return *meshes_; }
  SceneMeshes& meshes() { return *meshes_; }  // picking brings its copies up to date
  const SolverBackend& backend() const { return backend_; }
  // The Vulkan backend's device failed and the editor went on on its CPU reference.
  bool device_lost() const { return backend_.vulkan && editor_->solver() != backend_.vulkan; }
  // "cpu" or "vulkan": where the next op solves (for sessions and the panel).
  std::string backend_name() const { return device_lost() ? "cpu" : backend_.name; }
  const OpReport& last_solve() const { return last_; }
  // What the last action did ("saved PATH") or why it failed; empty after a successful edit.
  const std::string& message() const { return message_; }

 private:
  Workspace() = default;
  void edit(const EditRequest& request);

  VulkanContext* ctx_ = nullptr;
  std::string model_id_;
  std::unique_ptr<Editor> editor_;
  SolverBackend backend_;  // after the editor: the solver goes first, then the model it holds
  std::unique_ptr<SceneMeshes> meshes_;
  OpReport last_;
  std::string message_;
};

}  // namespace facesculpt
