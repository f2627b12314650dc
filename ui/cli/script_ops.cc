#include "script_ops.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <set>

#include "atomic_output.h"

namespace facesculpt::cli {

using json = nlohmann::json;

Result<OpReport> OpRunner::apply(size_t i, const json& op, Editor* e) const {
  OpReport rep;
  if (auto st = run(i, op, e, &rep); !st) return fail(st.error());
  return rep;
}

Status OpRunner::run(size_t i, const json& op, Editor* e, OpReport* rep) const {
  const std::string at = "op " + std::to_string(i);
  if (!op.is_object() || !op.contains("op") || !op["op"].is_string()) return fail(at + ": needs \"op\": NAME");
  const std::string kind = op["op"];
  static const std::map<std::string, std::set<std::string>> fields = {
      {"mode", {"mode"}},
      {"drag", {"vertex", "landmark", "near", "to", "by", "inner", "outer"}},
      {"drag2d", {"vertex", "landmark", "near", "view", "to_px", "inner", "outer"}},
      {"semantic", {"feature", "value", "region"}},
      {"bone", {"bone", "pc", "value"}},
      {"bone_move", {"bone", "translate", "rotate_deg"}},
      {"bake", {}},
      {"symmetry", {"on"}},
      {"undo", {}},
      {"redo", {}},
      {"random", {"seed", "scale"}}};
  auto spec = fields.find(kind);
  if (spec == fields.end()) return fail(at + ": unknown op '" + kind + "'");
  for (auto it = op.begin(); it != op.end(); ++it)
    if (it.key() != "op" && !spec->second.count(it.key()))
      return fail(at + " (" + kind + "): unknown field '" + it.key() + "'");
  const std::string where = at + " (" + kind + ")";
  auto number = [&](const json& o, const std::string& k, double def, bool required) -> Result<double> {
    if (!o.contains(k)) {
      if (required) return fail(where + ": missing \"" + k + "\"");
      return def;
    }
    if (!o[k].is_number() || !std::isfinite(o[k].get<double>())) return fail(where + ": \"" + k + "\" must be a finite number");
    return o[k].get<double>();
  };
  auto vec3 = [&](const json& o, const std::string& k) -> Result<Vec3> {
    if (!o.contains(k)) return fail(where + ": missing \"" + k + "\"");
    const json& a = o[k];
    if (!a.is_array() || a.size() != 3) return fail(where + ": \"" + k + "\" must be [x, y, z]");
    Vec3 v;
    for (int c = 0; c < 3; ++c) {
      if (!a[c].is_number() || !std::isfinite(a[c].get<double>())) return fail(where + ": \"" + k + "\" has NaN, Inf or a non-number");
      v[c] = a[c];
    }
    return v;
  };
  // A point: exactly one of "vertex", "landmark", "near" (the vertex nearest to it now).
  auto point = [&](const json& o) -> Result<int> {
    const int n = int(o.contains("vertex")) + int(o.contains("landmark")) + int(o.contains("near"));
    if (n != 1) return fail(where + ": give exactly one of \"vertex\", \"landmark\", \"near\"");
    if (o.contains("vertex")) {
      if (!o["vertex"].is_number_integer()) return fail(where + ": \"vertex\" must be an integer");
      const long v = o["vertex"];
      if (v < 0 || v >= long(model_.mean_face.size()))
        return fail(where + ": vertex " + std::to_string(v) + " out of range (the model has " +
                    std::to_string(model_.mean_face.size()) + ")");
      return int(v);
    }
    if (o.contains("landmark")) {
      if (!o["landmark"].is_string()) return fail(where + ": \"landmark\" must be a name");
      auto it = model_.landmarks.find(o["landmark"].get<std::string>());
      if (it == model_.landmarks.end()) return fail(where + ": unknown landmark '" + o["landmark"].get<std::string>() + "'");
      return it->second;
    }
    auto p = vec3(o, "near");
    if (!p) return fail(p.error());
    const auto X = e ? e->face() : model_.mean_face;
    int best = 0;
    for (size_t v = 1; v < X.size(); ++v)
      if ((X[v] - *p).squaredNorm() < (X[best] - *p).squaredNorm()) best = int(v);
    return best;
  };
  auto radii = [&](const json& o, double* inner, double* outer, double di, double dout) -> Status {
    auto a = number(o, "inner", di, false);
    if (!a) return fail(a.error());
    auto b = number(o, "outer", dout, false);
    if (!b) return fail(b.error());
    if (*a < 0 || *b <= *a) return fail(where + ": needs 0 <= inner < outer");
    *inner = *a;
    *outer = *b;
    return Ok{};
  };
  Result<OpReport> r = OpReport{};
  if (kind == "mode") {
    if (!op.contains("mode") || !op["mode"].is_string()) return fail(where + ": needs \"mode\": direct|semantic|anatomical");
    auto m = parse_mode(op["mode"]);
    if (!m) return fail(where + ": " + m.error());
    if (e) r = e->set_mode(*m);
  } else if (kind == "drag") {
    auto v = point(op);
    if (!v) return fail(v.error());
    if (op.contains("to") == op.contains("by")) return fail(where + ": give exactly one of \"to\" and \"by\"");
    auto t = vec3(op, op.contains("to") ? "to" : "by");
    if (!t) return fail(t.error());
    double inner, outer;
    if (auto st = radii(op, &inner, &outer, 15, 40); !st) return st;
    if (e) r = e->drag(*v, op.contains("to") ? *t : e->face()[*v] + *t, inner, outer);
  } else if (kind == "drag2d") {
    auto v = point(op);
    if (!v) return fail(v.error());
    if (!op.contains("view") || !op["view"].is_object()) return fail(where + ": needs \"view\": {eye, target, up, fov_deg, width, height}");
    const json& jv = op["view"];
    View view;
    for (auto it = jv.begin(); it != jv.end(); ++it)
      if (!std::set<std::string>{"eye", "target", "up", "fov_deg", "width", "height"}.count(it.key()))
        return fail(where + ": unknown view field '" + it.key() + "'");
    for (auto [k, dst] : {std::pair<const char*, Vec3*>{"eye", &view.eye}, {"target", &view.target}, {"up", &view.up}})
      if (jv.contains(k)) {
        auto x = vec3(jv, k);
        if (!x) return fail(x.error());
        *dst = *x;
      }
    auto fov = number(jv, "fov_deg", view.fov_deg, false);
    auto w = number(jv, "width", view.width, false), h = number(jv, "height", view.height, false);
    if (!fov || !w || !h) return fail(!fov ? fov.error() : !w ? w.error() : h.error());
    if (*fov <= 0 || *fov >= 180 || *w < 1 || *h < 1) return fail(where + ": view needs 0 < fov_deg < 180 and width, height >= 1");
    view.fov_deg = *fov;
    view.width = int(*w);
    view.height = int(*h);
    if (!op.contains("to_px") || !op["to_px"].is_array() || op["to_px"].size() != 2 || !op["to_px"][0].is_number() ||
        !op["to_px"][1].is_number() || !std::isfinite(op["to_px"][0].get<double>()) || !std::isfinite(op["to_px"][1].get<double>()))
      return fail(where + ": needs \"to_px\": [u, v] (finite numbers)");
    double inner, outer;
    if (auto st = radii(op, &inner, &outer, 15, 40); !st) return st;
    if (e) r = e->drag2d(*v, view, {op["to_px"][0].get<double>(), op["to_px"][1].get<double>()}, inner, outer);
  } else if (kind == "semantic") {
    if (!op.contains("feature") || !op["feature"].is_string()) return fail(where + ": needs \"feature\"");
    const std::string f = op["feature"];
    bool known = false;
    for (const auto& s : model_.semantics) known |= s.name == f;
    if (!known) return fail(where + ": unknown feature '" + f + "' (age, bmi, gender, african, asian, caucasian)");
    auto value = number(op, "value", 0, true);
    if (!value) return fail(value.error());
    std::optional<Region> region;
    if (op.contains("region")) {
      const json& jr = op["region"];
      if (!jr.is_object()) return fail(where + ": \"region\" must be {vertex|landmark|near, inner, outer}");
      for (auto it = jr.begin(); it != jr.end(); ++it)
        if (!std::set<std::string>{"vertex", "landmark", "near", "inner", "outer"}.count(it.key()))
          return fail(where + ": unknown region field '" + it.key() + "'");
      auto c = point(jr);
      if (!c) return fail(c.error());
      Region g;
      if (auto st = radii(jr, &g.inner, &g.outer, 15, 40); !st) return st;
      g.center = e ? e->face()[*c] : model_.mean_face[*c];
      region = g;
    }
    if (e) r = e->semantic(f, *value, region);
  } else if (kind == "bone") {
    if (!op.contains("bone") || !op["bone"].is_string() || (op["bone"] != "skull" && op["bone"] != "jaw"))
      return fail(where + ": \"bone\" must be \"skull\" or \"jaw\"");
    const int bone = op["bone"] == "skull" ? 0 : 1;
    if (!op.contains("pc") || !op["pc"].is_number_integer()) return fail(where + ": needs \"pc\": INDEX");
    const long pc = op["pc"];
    const long modes = (bone == 0 ? model_.skull : model_.jaw).variance.size();
    if (pc < 0 || pc >= modes) return fail(where + ": pc " + std::to_string(pc) + " out of range (" + std::to_string(modes) + " modes)");
    auto value = number(op, "value", 0, true);
    if (!value) return fail(value.error());
    if (e) r = e->bone_pc(bone, int(pc), *value);
  } else if (kind == "bone_move") {
    if (!op.contains("bone") || op["bone"] != "jaw") return fail(where + ": only \"bone\": \"jaw\" moves");
    Vec3 t = Vec3::Zero(), rot = Vec3::Zero();
    if (op.contains("translate")) {
      auto x = vec3(op, "translate");
      if (!x) return fail(x.error());
      t = *x;
    }
    if (op.contains("rotate_deg")) {
      auto x = vec3(op, "rotate_deg");
      if (!x) return fail(x.error());
      rot = *x;
    }
    if (e) r = e->move_jaw(t, rot);
  } else if (kind == "bake") {
    if (e) r = e->bake();
  } else if (kind == "symmetry") {
    if (!op.contains("on") || !op["on"].is_boolean()) return fail(where + ": needs \"on\": true|false");
    if (e) r = e->set_symmetry(op["on"]);
  } else if (kind == "undo") {
    if (e) r = e->undo();
  } else if (kind == "redo") {
    if (e) r = e->redo();
  } else if (kind == "random") {
    auto seed = number(op, "seed", 1, false);
    auto scale = number(op, "scale", 1, false);
    if (!seed || !scale) return fail(!seed ? seed.error() : scale.error());
    if (*scale < 0 || *seed < 0) return fail(where + ": seed and scale must be >= 0");
    if (e) r = e->random_face(uint64_t(*seed), *scale);
  }
  if (!r) return fail(where + ": " + r.error());
  if (rep) *rep = *r;
  return Ok{};
}

namespace {

std::string hex(uint64_t h) {
  char s[17];
  std::snprintf(s, sizeof s, "%016llx", (unsigned long long)h);
  return s;
}

}  // namespace

Result<json> read_script(const std::string& path, const Model& model) {
  const std::string where = "script " + path;
  std::ifstream f(path);
  if (!f) return fail(where + ": cannot open");
  json s;
  try {
    s = json::parse(f);
  } catch (const json::exception& e) {
    return fail(where + ": not JSON: " + e.what());
  }
  if (!s.is_object() || !s.contains("version") || s["version"] != 1 || !s.contains("ops") || !s["ops"].is_array())
    return fail(where + ": needs {\"version\": 1, \"ops\": [...]}");
  for (auto it = s.begin(); it != s.end(); ++it)
    if (it.key() != "version" && it.key() != "ops") return fail(where + ": unknown field '" + it.key() + "'");
  const OpRunner checker(model);
  for (size_t i = 0; i < s["ops"].size(); ++i)
    if (auto st = checker.check(i, s["ops"][i]); !st) return fail(where + ": " + st.error());
  return s["ops"];
}

std::string model_identity(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  uint64_t h = 1469598103934665603ull;
  char buf[1 << 16];
  while (f.read(buf, sizeof buf) || f.gcount() > 0) {
    for (std::streamsize i = 0; i < f.gcount(); ++i) h = (h ^ uint8_t(buf[i])) * 1099511628211ull;
    if (!f) break;
  }
  return hex(h);
}

std::string face_hash(const std::vector<Vec3>& X) {
  uint64_t h = 1469598103934665603ull;
  for (const Vec3& v : X)
    for (int c = 0; c < 3; ++c) {
      const double d = v[c];
      uint64_t bits;
      std::memcpy(&bits, &d, 8);
      for (int b = 0; b < 8; ++b) h = (h ^ ((bits >> (8 * b)) & 0xff)) * 1099511628211ull;
    }
  return hex(h);
}

Result<Session> read_session(const std::string& path, const std::string& model_id) {
  std::ifstream f(path);
  if (!f) return fail("session " + path + ": cannot open");
  json s;
  try {
    s = json::parse(f);
  } catch (const json::exception& e) {
    return fail("session " + path + ": not JSON: " + e.what());
  }
  if (!s.is_object() || s.value("format", "") != "facesculpt-session" || s.value("version", 0) != 1 ||
      !s.contains("ops") || !s["ops"].is_array())
    return fail("session " + path + ": not a facesculpt session (version 1)");
  if (s.value("model", "") != model_id)
    return fail("session " + path + " was made with another model (" + s.value("model", "?") + ", this one is " +
                model_id + ")");
  Session out;
  out.seed = s.value("seed", uint64_t(1));
  out.face = s.value("face", "");
  out.ops = s["ops"];
  return out;
}

Status write_session(const std::string& path, const std::string& model_id, const Session& s, const std::string& backend) {
  const json j = {{"format", "facesculpt-session"}, {"version", 1}, {"model", model_id}, {"seed", s.seed},
                  {"backend", backend}, {"face", s.face}, {"ops", s.ops}};
  return write_file_atomic(path, j.dump(1) + "\n");
}

}  // namespace facesculpt::cli
