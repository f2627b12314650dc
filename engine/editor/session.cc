#include "editor/session.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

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

Result<json> parse_json(std::istream& in, const std::string& where) {
  try {
    return json::parse(in);
  } catch (const json::exception& e) { return fail(where + ": not JSON: " + e.what()); }
}

Result<json> read_json(const std::string& path, const std::string& where) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return fail(where + ": cannot open");
  return parse_json(f, where);
}

// A field that is a string, or "" (json::value throws where the field has another type).
std::string text_field(const json& j, const char* key) {
  auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : "";
}

bool version_1(const json& j) {
  auto it = j.find("version");
  return it != j.end() && it->is_number_integer() && *it == 1;
}

uint32_t le32(const char* p) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | uint8_t(p[i]);
  return v;
}

// The JSON chunk of a GLB (binary glTF 2.0): the header's length is the file's, and the first
// chunk is JSON and fits in it, checked before its bytes are read.
Result<json> glb_json(std::ifstream& f, const std::string& where) {
  char head[20];
  f.seekg(0, std::ios::end);
  const std::streamoff size = f.tellg();
  f.seekg(0);
  if (size < 20 || !f.read(head, 20)) return fail(where + ": a GLB shorter than its headers");
  if (le32(head + 4) != 2) return fail(where + ": a GLB of version " + std::to_string(le32(head + 4)) + " (not 2)");
  if (le32(head + 8) != uint64_t(size))
    return fail(where + ": the GLB header says " + std::to_string(le32(head + 8)) + " bytes, the file has " +
                std::to_string(size));
  const uint32_t length = le32(head + 12);
  if (le32(head + 16) != 0x4E4F534Au) return fail(where + ": the GLB's first chunk is not JSON");
  if (length > uint64_t(size) - 20) return fail(where + ": the GLB's JSON chunk runs past the end of the file");
  std::string text(length, '\0');
  if (!f.read(text.data(), length)) return fail(where + ": cannot read the GLB's JSON chunk");
  std::istringstream in(text);
  return parse_json(in, where);
}

// glTF writers keep numbers as 32-bit integers or doubles, so a larger integer (a seed) comes
// back as an integral double: those become integers again, in place (a double field reads the
// same value). A session's numbers lie at most six levels deep (session, ops, op, view, eye,
// number); deeper values are left as they are (the op reader refuses them), so a hostile file
// cannot make the recursion deep. (Nothing here copies a subtree: nlohmann's copy recurses.)
void restore_integers(json* j, int depth = 0) {
  if ((j->is_object() || j->is_array()) && depth < 8) {
    for (auto& x : *j) restore_integers(&x, depth + 1);
  } else if (j->is_number_float()) {
    const double d = j->get<double>();
    if (std::abs(d) < 9007199254740992.0 && d == std::floor(d)) *j = d >= 0 ? json(uint64_t(d)) : json(int64_t(d));
  }
}

// A session file's JSON, or the session in the character code of a glTF (a JSON with an
// "asset") or a GLB (starting "glTF").
Result<json> read_session_json(const std::string& path, const std::string& where) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return fail(where + ": cannot open");
  char magic[4] = {};
  f.read(magic, 4);
  f.clear();
  auto j = std::memcmp(magic, "glTF", 4) == 0 ? glb_json(f, where) : (f.seekg(0), parse_json(f, where));
  if (!j || !j->is_object() || !j->contains("asset")) return j;
  json* code = nullptr;
  if (auto a = j->find("asset"); a->is_object())
    if (auto x = a->find("extras"); x != a->end() && x->is_object())
      if (auto c = x->find("facesculpt"); c != x->end() && c->is_object()) code = &*c;
  if (!code) return fail(where + ": a glTF without a facesculpt character code (asset.extras.facesculpt)");
  if (text_field(*code, "format") != "facesculpt-character" || !version_1(*code) || !code->contains("session"))
    return fail(where + ": the glTF's character code is not version 1 of facesculpt-character");
  json session = std::move((*code)["session"]);
  restore_integers(&session);
  return session;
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

Result<Session> session_from_json(const json& s, const Model& model, const std::string& model_id,
                                  const std::string& where) {
  if (!s.is_object() || text_field(s, "format") != "facesculpt-session" || !version_1(s) || !s.contains("ops") ||
      !s["ops"].is_array())
    return fail(where + ": not a facesculpt session (version 1)");
  if (text_field(s, "model") != model_id)
    return fail(where + " was made with another model (" + text_field(s, "model") + ", this one is " + model_id + ")");
  if (s.contains("seed") && !s["seed"].is_number_unsigned()) return fail(where + ": \"seed\" must be an integer >= 0");
  Session out;
  out.model = model_id;
  out.seed = s.value("seed", uint64_t(1));
  out.backend = text_field(s, "backend");
  out.face = text_field(s, "face");
  auto ops = read_ops(s["ops"], model, where);
  if (!ops) return ops;
  out.ops = std::move(*ops);
  return out;
}

Result<Session> read_session(const std::string& path, const Model& model, const std::string& model_id) {
  const std::string where = "session " + path;
  auto s = read_session_json(path, where);
  if (!s) return s;
  return session_from_json(*s, model, model_id, where);
}

json session_to_json(const Session& s) {
  json ops = json::array();
  for (const EditOp& op : s.ops) ops.push_back(edit_op_to_json(op));
  return {{"format", "facesculpt-session"}, {"version", 1},   {"model", s.model}, {"seed", s.seed},
          {"backend", s.backend},           {"face", s.face}, {"ops", ops}};
}

Status write_session(const std::string& path, const Session& s) {
  return write_file_atomic(path, session_to_json(s).dump(1) + "\n");
}

json character_code(const Session& session, const Editor& editor) {
  json sliders = json::object();
  for (const SemanticDirection& d : editor.model().semantics) sliders[d.name] = editor.slider(d.name);
  return {
      {"format", "facesculpt-character"}, {"version", 1}, {"session", session_to_json(session)}, {"sliders", sliders}};
}

Result<std::vector<EditOp>> read_script(const std::string& path, const Model& model) {
  const std::string where = "script " + path;
  auto s = read_json(path, where);
  if (!s) return s;
  if (!s->is_object() || !s->contains("version") || (*s)["version"] != 1 || !s->contains("ops") ||
      !(*s)["ops"].is_array())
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
  if (auto back = replay(editor, previous, reports); !back)
    return fail(st.error() + "; and restoring: " + back.error());
  return st;
}

Session session_of(const Editor& editor, const std::string& model_id, const std::string& backend) {
  return {model_id, editor.seed(), backend, face_hash(editor.face()), editor.log()};
}

}  // namespace facesculpt
