#include "editor/session.h"

#include <cstdio>
#include <cstring>
#include <fstream>

#include "atomic_output.h"

namespace facesculpt {
namespace {

using json = nlohmann::json;

constexpr uint64_t kFnvOffset = 1469598103934665603ull, kFnvPrime = 1099511628211ull;

std::string hex(uint64_t h) {
  char s[17];
  std::snprintf(s, sizeof s, "%016llx", (unsigned long long)h);
  return s;
}

Result<json> read_json(const std::string& path, const std::string& where) {
  std::ifstream f(path);
  if (!f) return fail(where + ": cannot open");
  try {
    return json::parse(f);
  } catch (const json::exception& e) {
    return fail(where + ": not JSON: " + e.what());
  }
}

// Every op of `list` read and checked against `model`; errors "WHERE: op I (NAME): ...".
Result<std::vector<EditOp>> read_ops(const json& list, const Model& model, const std::string& where) {
  std::vector<EditOp> ops;
  for (size_t i = 0; i < list.size(); ++i) {
    auto op = read_edit_op(list[i], model, "op " + std::to_string(i));
    if (!op) return fail(where + ": " + op.error());
    ops.push_back(std::move(*op));
  }
  return ops;
}

}  // namespace

std::string model_identity(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  uint64_t h = kFnvOffset;
  char buf[1 << 16];
  while (f.read(buf, sizeof buf) || f.gcount() > 0) {
    for (std::streamsize i = 0; i < f.gcount(); ++i) h = (h ^ uint8_t(buf[i])) * kFnvPrime;
    if (!f) break;
  }
  return hex(h);
}

std::string face_hash(const std::vector<Vec3>& X) {
  uint64_t h = kFnvOffset;
  for (const Vec3& v : X)
    for (int c = 0; c < 3; ++c) {
      const double d = v[c];
      uint64_t bits;
      std::memcpy(&bits, &d, 8);
      for (int b = 0; b < 8; ++b) h = (h ^ ((bits >> (8 * b)) & 0xff)) * kFnvPrime;
    }
  return hex(h);
}

Result<Session> read_session(const std::string& path, const Model& model, const std::string& model_id) {
  const std::string where = "session " + path;
  auto s = read_json(path, where);
  if (!s) return s;
  if (!s->is_object() || s->value("format", "") != "facesculpt-session" || s->value("version", 0) != 1 ||
      !s->contains("ops") || !(*s)["ops"].is_array())
    return fail(where + ": not a facesculpt session (version 1)");
  if (s->value("model", "") != model_id)
    return fail(where + " was made with another model (" + s->value("model", "?") + ", this one is " + model_id + ")");
  if (s->contains("seed") && !(*s)["seed"].is_number_unsigned()) return fail(where + ": \"seed\" must be an integer >= 0");
  Session out;
  out.model = model_id;
  out.seed = s->value("seed", uint64_t(1));
  out.backend = s->contains("backend") && (*s)["backend"].is_string() ? (*s)["backend"].get<std::string>() : "";
  out.face = s->contains("face") && (*s)["face"].is_string() ? (*s)["face"].get<std::string>() : "";
  auto ops = read_ops((*s)["ops"], model, where);
  if (!ops) return ops;
  out.ops = std::move(*ops);
  return out;
}

Status write_session(const std::string& path, const Session& s) {
  json ops = json::array();
  for (const EditOp& op : s.ops) ops.push_back(edit_op_to_json(op));
  const json j = {{"format", "facesculpt-session"}, {"version", 1}, {"model", s.model}, {"seed", s.seed},
                  {"backend", s.backend}, {"face", s.face}, {"ops", ops}};
  return write_file_atomic(path, j.dump(1) + "\n");
}

Result<std::vector<EditOp>> read_script(const std::string& path, const Model& model) {
  const std::string where = "script " + path;
  auto s = read_json(path, where);
  if (!s) return s;
  if (!s->is_object() || !s->contains("version") || (*s)["version"] != 1 || !s->contains("ops") || !(*s)["ops"].is_array())
    return fail(where + ": needs {\"version\": 1, \"ops\": [...]}");
  for (auto it = s->begin(); it != s->end(); ++it)
    if (it.key() != "version" && it.key() != "ops") return fail(where + ": unknown field '" + it.key() + "'");
  return read_ops((*s)["ops"], model, where);
}

Result<OpReport> apply_numbered(Editor* editor, const EditOp& op, size_t index) {
  auto r = editor->apply(op);
  if (r) return r;
  const std::string name = edit_op_name(op);  // the editor's message starts with it: said once
  std::string why = r.error();
  if (why.rfind(name + ": ", 0) == 0) why = why.substr(name.size() + 2);
  return fail("op " + std::to_string(index) + " (" + name + "): " + why);
}

Status replay(Editor* editor, const std::vector<EditOp>& ops, std::vector<OpReport>* reports) {
  for (size_t i = 0; i < ops.size(); ++i) {
    auto r = apply_numbered(editor, ops[i], i);
    if (!r) return r;
    if (reports) reports->push_back(*r);
  }
  return Ok{};
}

Status open_session(Editor* editor, const Session& session, std::vector<OpReport>* reports) {
  const uint64_t seed = editor->seed();
  const std::vector<EditOp> previous = editor->log();
  Status st = editor->reset(session.seed);
  if (st) st = replay(editor, session.ops, reports);
  if (st) return st;
  if (auto back = editor->reset(seed); !back) return fail(st.error() + "; and restoring: " + back.error());
  if (auto back = replay(editor, previous, reports); !back) return fail(st.error() + "; and restoring: " + back.error());
  return st;
}

Session session_of(const Editor& editor, const std::string& model_id, const std::string& backend) {
  return {model_id, editor.seed(), backend, face_hash(editor.face()), editor.log()};
}

}  // namespace facesculpt
