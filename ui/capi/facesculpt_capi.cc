// The C ABI over the engine (facesculpt.h): handles own the C++ objects, every entry point
// turns errors (and any exception) into an fs_result and a one-line message.
#include <cstring>
#include <memory>
#include <new>
#include <nlohmann/json.hpp>
#include <string>

#include "editor/editor.h"
#include "editor/face_export.h"
#include "editor/session.h"
#include "facesculpt.h"
#include "mesh.h"
#include "model/model_io.h"
#include "solver/gauss_newton.h"
#if FACESCULPT_HAVE_VULKAN
#include "vulkan_solver.h"
#endif

using namespace facesculpt;

struct fs_model {
  Model model;
  std::string id;  // model_identity of its file, for sessions
  std::string error;
};

struct fs_editor {
  std::string model_id;
#if FACESCULPT_HAVE_VULKAN
  std::unique_ptr<VulkanContext> context;  // adopted: destroys nothing of the host's
#endif
  std::unique_ptr<Editor> editor;
  std::unique_ptr<Solver> solver;  // made for editor->model(), so it goes first
#if FACESCULPT_HAVE_VULKAN
  VulkanSolver* vulkan = nullptr;
#endif
  std::string backend, error;  // backend: the one it was made on

  // The Vulkan solver while the editor still solves on it; null on the cpu and once its device
  // failed and the editor went on on its CPU reference.
#if FACESCULPT_HAVE_VULKAN
  VulkanSolver* on_device() const { return vulkan && editor->solver() == vulkan ? vulkan : nullptr; }
#endif
  bool device_lost() const {
#if FACESCULPT_HAVE_VULKAN
    return vulkan && !on_device();
#else
    return false;
#endif
  }
  // "cpu" or "vulkan (NAME)": where the next op solves.
  const char* backend_now() const { return device_lost() ? "cpu" : backend.c_str(); }
  std::string backend_name() const {
    const std::string b = backend_now();
    return b.substr(0, b.find(' '));
  }

  ~fs_editor() {
    if (editor && editor->in_flight()) (void)editor->poll(true);
    solver.reset();
    editor.reset();
  }
};

namespace {

thread_local std::string last_error;

fs_result failed(std::string* slot, fs_result code, const std::string& message) {
  last_error = message;
  if (slot) *slot = message;
  return code;
}

// Runs `body`, turning an escaping exception into FS_ERROR_INTERNAL.
template <class F>
fs_result guarded(std::string* slot, F&& body) {
  try {
    return body();
  } catch (const std::bad_alloc&) {
    return failed(slot, FS_ERROR_INTERNAL, "out of memory");
  } catch (const std::exception& e) {
    return failed(slot, FS_ERROR_INTERNAL, std::string("internal error: ") + e.what());
  } catch (...) { return failed(slot, FS_ERROR_INTERNAL, "internal error"); }
}

// What an Editor::apply error was: its solve's (the solver's own messages name the backend
// or the solve), or the op's (refused before anything ran).
// A failed device by the error's kind; a solve that diverged or rose, and Vulkan refusing a
// request, by its message.
template <class R>
fs_result code_of(const R& r) {
  if (r.kind() == ErrorKind::kDevice || r.error().find("vulkan") != std::string::npos) return FS_ERROR_DEVICE;
  if (r.error().find("the solve ") != std::string::npos) return FS_ERROR_SOLVE;
  return FS_ERROR_INVALID_ARGUMENT;
}

Result<EditOp> parse_op(const char* op_json, const Model& model) {
  if (!op_json) return fail("op: null");
  nlohmann::json j = nlohmann::json::parse(op_json, nullptr, false);
  if (j.is_discarded()) return fail("op: not JSON");
  return read_edit_op(j, model, "op");
}

void fill(const OpReport& r, fs_report* out) {
  if (!out) return;
  *out = {r.solved ? 1 : 0, r.gn_iterations, r.pcg_iterations, r.solve_ms,
          r.energy_before,  r.energy_after,  r.h2d_bytes,      r.d2h_bytes};
}

fs_result make_editor(const fs_model* model, uint64_t seed, fs_editor** out) {
  auto e = std::make_unique<fs_editor>();
  e->model_id = model->id;
  e->editor = std::make_unique<Editor>(model->model, seed);
  *out = e.release();
  return FS_OK;
}

}  // namespace

extern "C" {

uint32_t fs_version(void) { return FS_MAKE_VERSION(FS_VERSION_MAJOR, FS_VERSION_MINOR, FS_VERSION_PATCH); }

const char* fs_version_string(void) {
  static const char* v = "0.1.0";
  static_assert(FS_VERSION_MAJOR == 0 && FS_VERSION_MINOR == 1 && FS_VERSION_PATCH == 0, "fs_version_string");
  return v;
}

const char* fs_last_error(void) { return last_error.c_str(); }

fs_result fs_model_load(const char* path, fs_model** out) {
  if (!path || !out) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_model_load: null argument");
  *out = nullptr;
  return guarded(nullptr, [&] {
    auto m = load_model(path);
    if (!m) return failed(nullptr, FS_ERROR_IO, m.error());
    *out = new fs_model{std::move(*m), model_identity(path), ""};
    return FS_OK;
  });
}

void fs_model_destroy(fs_model* model) { delete model; }

const char* fs_model_last_error(const fs_model* model) { return model ? model->error.c_str() : ""; }

uint32_t fs_model_vertex_count(const fs_model* model) { return model ? uint32_t(model->model.mean_face.size()) : 0; }

uint32_t fs_model_triangle_count(const fs_model* model) {
  return model ? uint32_t(triangulate(model->model.faces).size()) : 0;
}

fs_result fs_model_triangles(const fs_model* model, uint32_t* indices, size_t capacity) {
  if (!model || !indices) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_model_triangles: null argument");
  std::string* slot = &const_cast<fs_model*>(model)->error;
  return guarded(slot, [&] {
    const std::vector<Triangle> T = triangulate(model->model.faces);
    if (capacity < 3 * T.size())
      return failed(slot, FS_ERROR_INVALID_ARGUMENT,
                    "fs_model_triangles: capacity " + std::to_string(capacity) + " < " + std::to_string(3 * T.size()));
    for (size_t i = 0; i < T.size(); ++i) {
      indices[3 * i] = uint32_t(T[i].a);
      indices[3 * i + 1] = uint32_t(T[i].b);
      indices[3 * i + 2] = uint32_t(T[i].c);
    }
    return FS_OK;
  });
}

int32_t fs_model_landmark(const fs_model* model, const char* name) {
  if (!model || !name) return -1;
  auto it = model->model.landmarks.find(name);
  return it == model->model.landmarks.end() ? -1 : int32_t(it->second);
}

uint32_t fs_model_expression_count(const fs_model* model) {
  return model ? uint32_t(model->model.expressions.size()) : 0;
}

const char* fs_model_expression_name(const fs_model* model, uint32_t index) {
  if (!model || index >= model->model.expressions.size()) return nullptr;
  return model->model.expressions[index].name.c_str();
}

uint32_t fs_model_bone_count(const fs_model* model) {
  return model ? uint32_t(model->model.character.bones.size()) : 0;
}

const char* fs_model_bone_name(const fs_model* model, uint32_t index) {
  if (!model || index >= model->model.character.bones.size()) return nullptr;
  return model->model.character.bones[index].name.c_str();
}

int32_t fs_model_bone_parent(const fs_model* model, uint32_t index) {
  if (!model || index >= model->model.character.bones.size()) return -1;
  return model->model.character.bones[index].parent;
}

fs_result fs_editor_create_cpu(const fs_model* model, uint64_t seed, fs_editor** out) {
  if (!model || !out) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_create_cpu: null argument");
  *out = nullptr;
  return guarded(nullptr, [&] {
    if (fs_result r = make_editor(model, seed, out); r != FS_OK) return r;
    (*out)->solver = std::make_unique<GaussNewtonSolver>();
    (*out)->editor->set_solver((*out)->solver.get());
    (*out)->backend = "cpu";
    return FS_OK;
  });
}

fs_result fs_editor_create_vulkan(const fs_model* model, uint64_t seed, const fs_vulkan_device* device,
                                  fs_editor** out) {
  if (!model || !device || !out)
    return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_create_vulkan: null argument");
  *out = nullptr;
#if FACESCULPT_HAVE_VULKAN
  return guarded(nullptr, [&] {
    VulkanContext::External ext;
    ext.instance = static_cast<VkInstance>(device->instance);
    ext.physical_device = static_cast<VkPhysicalDevice>(device->physical_device);
    ext.device = static_cast<VkDevice>(device->device);
    ext.queue_family = device->queue_family;
    ext.queue = static_cast<VkQueue>(device->queue);
    ext.get_instance_proc_addr = reinterpret_cast<PFN_vkGetInstanceProcAddr>(device->get_instance_proc_addr);
    auto ctx = VulkanContext::adopt(ext);
    if (!ctx) return failed(nullptr, FS_ERROR_DEVICE, ctx.error());
    fs_editor* e = nullptr;
    if (fs_result r = make_editor(model, seed, &e); r != FS_OK) return r;
    std::unique_ptr<fs_editor> owned(e);
    owned->context = std::move(*ctx);
    auto vs = VulkanSolver::create(owned->context.get(), owned->editor->model());
    if (!vs) return failed(nullptr, FS_ERROR_DEVICE, vs.error());
    owned->vulkan = vs->get();
    owned->solver = std::move(*vs);
    owned->editor->set_solver(owned->solver.get());
    // The solver starts at the rest parameters, not yet blended into the face buffer.
    if (auto st = owned->vulkan->show(owned->editor->params()); !st)
      return failed(nullptr, FS_ERROR_DEVICE, st.error());
    owned->backend = "vulkan (" + owned->context->device_name() + ")";
    *out = owned.release();
    return FS_OK;
  });
#else
  (void)seed;
  return failed(nullptr, FS_ERROR_DEVICE, "fs_editor_create_vulkan: this build has no Vulkan backend");
#endif
}

void fs_editor_destroy(fs_editor* editor) {
  try {
    delete editor;
  } catch (...) {}
}

const char* fs_editor_last_error(const fs_editor* editor) { return editor ? editor->error.c_str() : ""; }
const char* fs_editor_backend(const fs_editor* editor) { return editor ? editor->backend_now() : ""; }

int fs_editor_device_lost(const fs_editor* editor) { return editor && editor->device_lost() ? 1 : 0; }

fs_result fs_editor_apply(fs_editor* editor, const char* op_json, fs_gesture gesture, fs_report* report) {
  if (!editor) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_apply: null editor");
  std::string* slot = &editor->error;
  return guarded(slot, [&] {
    if (gesture < FS_GESTURE_WHOLE || gesture > FS_GESTURE_END)
      return failed(slot, FS_ERROR_INVALID_ARGUMENT,
                    "fs_editor_apply: gesture " + std::to_string(int(gesture)) + " is not one");
    if (editor->editor->in_flight()) return failed(slot, FS_ERROR_BUSY, "a solve is in flight (poll it first)");
    auto op = parse_op(op_json, editor->editor->model());
    if (!op) return failed(slot, FS_ERROR_INVALID_ARGUMENT, op.error());
    auto r = editor->editor->apply(*op, Gesture(int(gesture)));
    if (!r) return failed(slot, code_of(r), r.error());
    fill(*r, report);
    return FS_OK;
  });
}

fs_result fs_editor_submit(fs_editor* editor, const char* op_json) {
  if (!editor) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_submit: null editor");
  std::string* slot = &editor->error;
  return guarded(slot, [&] {
    if (editor->editor->in_flight()) return failed(slot, FS_ERROR_BUSY, "a solve is in flight (poll it first)");
    auto op = parse_op(op_json, editor->editor->model());
    if (!op) return failed(slot, FS_ERROR_INVALID_ARGUMENT, op.error());
    if (auto st = editor->editor->submit(*op); !st) return failed(slot, code_of(st), st.error());
    return FS_OK;
  });
}

fs_result fs_editor_poll(fs_editor* editor, int wait, fs_report* report) {
  if (!editor) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_poll: null editor");
  std::string* slot = &editor->error;
  return guarded(slot, [&] {
    if (!editor->editor->in_flight())
      return failed(slot, FS_ERROR_INVALID_ARGUMENT, "fs_editor_poll: nothing in flight");
    auto r = editor->editor->poll(wait != 0);
    if (!r) return failed(slot, code_of(r), r.error());
    if (!*r) return FS_NOT_READY;
    fill(**r, report);
    return FS_OK;
  });
}

uint32_t fs_editor_vertex_count(const fs_editor* editor) {
  return editor ? uint32_t(editor->editor->model().mean_face.size()) : 0;
}

fs_result fs_editor_face(fs_editor* editor, float* positions, float* normals, size_t vertex_capacity) {
  if (!editor || !positions) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_face: null argument");
  std::string* slot = &editor->error;
  return guarded(slot, [&] {
    const Model& m = editor->editor->model();
    const size_t V = m.mean_face.size();
    if (vertex_capacity < V)
      return failed(
          slot, FS_ERROR_INVALID_ARGUMENT,
          "fs_editor_face: capacity " + std::to_string(vertex_capacity) + " < " + std::to_string(V) + " vertices");
    if (editor->editor->in_flight()) return failed(slot, FS_ERROR_BUSY, "a solve is in flight (poll it first)");
    std::vector<Vec3> X, N;
#if FACESCULPT_HAVE_VULKAN
    if (VulkanSolver* vs = editor->on_device()) {  // the face shown: during a gesture, ahead of the editor's own
      auto f = vs->read_face(&N);
      if (!f) return failed(slot, FS_ERROR_DEVICE, f.error());
      X = std::move(*f);
    }
#endif
    if (X.empty()) {
      X = editor->editor->face();
      if (normals) N = vertex_normals(X, m.faces);
    }
    for (size_t v = 0; v < V; ++v)
      for (int c = 0; c < 3; ++c) {
        positions[3 * v + c] = float(X[v][c]);
        if (normals) normals[3 * v + c] = float(N[v][c]);
      }
    return FS_OK;
  });
}

fs_result fs_editor_expressions(fs_editor* editor, float* offsets, size_t float_capacity) {
  if (!editor || !offsets) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_expressions: null argument");
  std::string* slot = &editor->error;
  return guarded(slot, [&] {
    const Model& m = editor->editor->model();
    const size_t need = m.expressions.size() * m.mean_face.size() * 3;
    if (float_capacity < need)
      return failed(slot, FS_ERROR_INVALID_ARGUMENT,
                    "fs_editor_expressions: capacity " + std::to_string(float_capacity) + " < " + std::to_string(need) +
                        " floats");
    if (editor->editor->in_flight()) return failed(slot, FS_ERROR_BUSY, "a solve is in flight (poll it first)");
    auto morphs = expression_morphs(m, editor->editor->face());
    if (!morphs) return failed(slot, FS_ERROR_INTERNAL, morphs.error());
    size_t k = 0;
    for (const FaceMorph& f : *morphs)
      for (const Vec3& d : f.delta)
        for (int c = 0; c < 3; ++c) offsets[k++] = float(d[c]);
    return FS_OK;
  });
}

fs_result fs_editor_character_size(fs_editor* editor, uint32_t* vertex_count, uint32_t* triangle_count) {
  if (!editor || !vertex_count || !triangle_count)
    return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_character_size: null argument");
  std::string* slot = &editor->error;
  return guarded(slot, [&] {
    if (editor->editor->in_flight()) return failed(slot, FS_ERROR_BUSY, "a solve is in flight (poll it first)");
    if (editor->editor->model().character.empty())
      return failed(slot, FS_ERROR_INVALID_ARGUMENT, "fs_editor_character_size: the model carries no character");
    const Model& m = editor->editor->model();
    const CharacterTopology t = character_topology(m, m.faces, int(m.mean_face.size()));
    *vertex_count = uint32_t(t.vertex_count());
    *triangle_count = uint32_t(triangulate(t.F).size());
    return FS_OK;
  });
}

fs_result fs_editor_character(fs_editor* editor, float* positions, uint32_t* triangles, uint16_t* joints,
                              float* weights, float* inverse_bind, size_t vertex_capacity, size_t triangle_capacity,
                              size_t bone_capacity) {
  if (!editor) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_character: null editor");
  std::string* slot = &editor->error;
  return guarded(slot, [&] {
    if (editor->editor->in_flight()) return failed(slot, FS_ERROR_BUSY, "a solve is in flight (poll it first)");
    // No morph targets: an engine blends its own.
    auto body = exported_body(*editor->editor, exported_head(*editor->editor));
    if (!body) return failed(slot, FS_ERROR_INVALID_ARGUMENT, "fs_editor_character: " + body.error());
    const std::vector<Triangle> T = triangulate(body->topology.F);
    const size_t nv = body->V.size(), nb = body->bone_head.size();
    if ((positions || joints || weights) && vertex_capacity < nv)
      return failed(
          slot, FS_ERROR_INVALID_ARGUMENT,
          "fs_editor_character: vertex capacity " + std::to_string(vertex_capacity) + " < " + std::to_string(nv));
    if (triangles && triangle_capacity < T.size())
      return failed(slot, FS_ERROR_INVALID_ARGUMENT,
                    "fs_editor_character: triangle capacity " + std::to_string(triangle_capacity) + " < " +
                        std::to_string(T.size()));
    if (inverse_bind && bone_capacity < nb)
      return failed(slot, FS_ERROR_INVALID_ARGUMENT,
                    "fs_editor_character: bone capacity " + std::to_string(bone_capacity) + " < " + std::to_string(nb));
    for (size_t v = 0; v < nv; ++v)
      for (int k = 0; k < 4; ++k) {
        if (positions && k < 3) positions[3 * v + k] = float(body->V[v][k]);
        if (joints) joints[4 * v + k] = uint16_t(body->skin.joint[v][k]);
        if (weights) weights[4 * v + k] = body->skin.weight[v][k];
      }
    for (size_t t = 0; triangles && t < T.size(); ++t) {
      triangles[3 * t] = uint32_t(T[t].a);
      triangles[3 * t + 1] = uint32_t(T[t].b);
      triangles[3 * t + 2] = uint32_t(T[t].c);
    }
    for (size_t b = 0; inverse_bind && b < nb; ++b) {
      Eigen::Matrix4f inv = Eigen::Matrix4f::Identity();
      inv.block<3, 1>(0, 3) = -body->bone_head[b].cast<float>();
      std::copy(inv.data(), inv.data() + 16, inverse_bind + 16 * b);
    }
    return FS_OK;
  });
}

fs_result fs_editor_face_buffer(const fs_editor* editor, fs_face_buffer* out) {
  if (!editor || !out) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_face_buffer: null argument");
  std::string* slot = &const_cast<fs_editor*>(editor)->error;
#if FACESCULPT_HAVE_VULKAN
  if (VulkanSolver* vs = editor->on_device()) {
    *out = {reinterpret_cast<void*>(vs->face_buffer()), uint64_t(vs->face_buffer_size()), 32, 0, 16};
    return FS_OK;
  }
#endif
  return failed(slot, FS_ERROR_DEVICE,
                editor->device_lost()
                    ? "fs_editor_face_buffer: the editor's device failed; it goes on on the cpu (use fs_editor_face)"
                    : "fs_editor_face_buffer: the editor is on the cpu (use fs_editor_face)");
}

fs_result fs_editor_save_session(fs_editor* editor, const char* path) {
  if (!editor || !path) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_save_session: null argument");
  std::string* slot = &editor->error;
  return guarded(slot, [&] {
    if (editor->editor->in_flight()) return failed(slot, FS_ERROR_BUSY, "a solve is in flight (poll it first)");
    const std::string name = editor->backend_name();
    if (auto st = write_session(path, session_of(*editor->editor, editor->model_id, name)); !st)
      return failed(slot, FS_ERROR_IO, st.error());
    return FS_OK;
  });
}

fs_result fs_editor_open_session(fs_editor* editor, const char* path) {
  if (!editor || !path) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_open_session: null argument");
  std::string* slot = &editor->error;
  return guarded(slot, [&] {
    Editor& ed = *editor->editor;
    if (ed.in_flight()) return failed(slot, FS_ERROR_BUSY, "a solve is in flight (poll it first)");
    auto s = read_session(path, ed.model(), editor->model_id);
    if (!s) return failed(slot, FS_ERROR_IO, s.error());
    if (auto st = open_session(&ed, *s); !st)
      return failed(slot, FS_ERROR_SOLVE, "session " + std::string(path) + ": " + st.error());
    return FS_OK;
  });
}

fs_result fs_editor_export(fs_editor* editor, const char* path) {
  if (!editor || !path) return failed(nullptr, FS_ERROR_INVALID_ARGUMENT, "fs_editor_export: null argument");
  std::string* slot = &editor->error;
  return guarded(slot, [&] {
    const Editor& ed = *editor->editor;
    if (ed.in_flight() || ed.in_gesture())
      return failed(slot, FS_ERROR_BUSY, "fs_editor_export: a gesture is under way (end it first)");
    const std::string name = editor->backend_name();
    if (auto st = export_editor(path, ed, session_of(ed, editor->model_id, name)); !st)
      return failed(slot, FS_ERROR_IO, st.error());
    return FS_OK;
  });
}

}  // extern "C"
