#include "workspace.h"

#include <cstdio>

#include "editor/face_export.h"

namespace facesculpt {

Result<std::unique_ptr<Workspace>> Workspace::create(VulkanContext* ctx, Model model, std::string model_id,
                                                     const std::string& backend) {
  std::unique_ptr<Workspace> w(new Workspace());
  w->ctx_ = ctx;
  w->model_id_ = std::move(model_id);
  w->editor_ = std::make_unique<Editor>(std::move(model));
  // The solver is made for the editor's copy of the model, which it keeps on the device.
  auto b = make_solver_backend(w->editor_->model(), backend, ctx);
  if (!b) return b;
  w->backend_ = std::move(*b);
  if (!w->backend_.fallback_note.empty())
    std::fprintf(stderr, "facesculpt-studio: %s\n", w->backend_.fallback_note.c_str());
  w->editor_->set_solver(w->backend_.solver.get());
  auto meshes = SceneMeshes::create(ctx, w->editor_->model(), w->backend_.vulkan);
  if (!meshes) return meshes;
  w->meshes_ = std::move(*meshes);
  if (w->backend_.vulkan)  // the solver starts at the rest parameters, not yet blended
    if (auto st = w->backend_.vulkan->show(w->editor_->params()); !st) return st;
  if (auto st = w->meshes_->refresh(*w->editor_); !st) return st;
  return w;
}

Workspace::~Workspace() {
  // The meshes' buffers and the solver's may still be read by a frame or a solve in flight.
  if (ctx_)
    if (VkResult r = vkDeviceWaitIdle(ctx_->device()); r != VK_SUCCESS)
      std::fprintf(stderr, "facesculpt-studio: vkDeviceWaitIdle: %s\n", vk_result_name(r));
}

Status Workspace::replay_ops(const std::vector<EditOp>& ops) {
  std::vector<OpReport> reports;
  const Status st = replay(editor_.get(), ops, &reports);
  for (const OpReport& r : reports)
    if (r.solved) last_ = r;
  // Whatever replayed is shown, failure or not (an op that fails changes nothing; the editor
  // leaves the solver's face as its own).
  if (auto shown = meshes_->refresh(*editor_); !shown) return shown;
  return st;
}

// A session that fails to replay halfway leaves the work that was open (open_session).
Status Workspace::open(const Session& session) {
  std::vector<OpReport> reports;
  const Status st = open_session(editor_.get(), session, &reports);
  for (const OpReport& r : reports)
    if (r.solved) last_ = r;
  if (auto shown = meshes_->refresh(*editor_); !shown) return shown;
  return st;
}

Status Workspace::save(const std::string& path) const {
  return write_session(path, session_of(*editor_, model_id_, backend_name()));
}

void Workspace::edit(const EditRequest& request) {
  auto r = editor_->apply(request.op, request.gesture);
  if (!r) {
    message_ = r.error();
    return;
  }
  message_.clear();
  if (r->solved) last_ = *r;
  if (auto st = meshes_->refresh(*editor_); !st) message_ = st.error();
}

void Workspace::perform(const Action& action) {
  if (auto* e = std::get_if<EditRequest>(&action)) return edit(*e);
  if (auto* o = std::get_if<OpenSession>(&action)) {
    auto s = read_session(o->path, editor_->model(), model_id_);
    const Status st = s ? open(*s) : Status(s);
    message_ = st ? "opened " + o->path : st.error();
  } else if (auto* s = std::get_if<SaveSession>(&action)) {
    const Status st = save(s->path);
    message_ = st ? "saved " + s->path : st.error();
  } else if (auto* x = std::get_if<ExportHead>(&action)) {
    const Status st = export_editor(x->path, *editor_, session_of(*editor_, model_id_, backend_name()));
    message_ = st ? "exported " + x->path : st.error();
  }
}

}  // namespace facesculpt
