#include "editor/edit_op.h"

#include <climits>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "mesh.h"

namespace facesculpt {
namespace {

using json = nlohmann::json;

// The fields each op may have, besides "op".
const std::map<std::string, std::set<std::string>>& op_fields() {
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
      {"random", {"seed", "scale"}},
      {"bones_follow", {"on"}}};
  return fields;
}

// Reads the fields of one op; every error is one line starting with `where` ("op 3 (drag)").
class Reader {
 public:
  explicit Reader(std::string where) : where_(std::move(where)) {}
  Error error(const std::string& what) const { return fail(where_ + ": " + what); }

  Status known_fields(const json& o, const std::set<std::string>& allowed, const char* what) const {
    for (auto it = o.begin(); it != o.end(); ++it)
      if (it.key() != "op" && !allowed.count(it.key()))
        return error(std::string("unknown ") + what + " '" + it.key() + "'");
    return Ok{};
  }
  Result<double> number(const json& o, const std::string& k, double def, bool required) const {
    if (!o.contains(k)) {
      if (required) return error("missing \"" + k + "\"");
      return def;
    }
    if (!o[k].is_number() || !std::isfinite(o[k].get<double>())) return error("\"" + k + "\" must be a finite number");
    return o[k].get<double>();
  }
  Result<Vec3> vec3(const json& o, const std::string& k) const {
    if (!o.contains(k)) return error("missing \"" + k + "\"");
    const json& a = o[k];
    if (!a.is_array() || a.size() != 3) return error("\"" + k + "\" must be [x, y, z]");
    Vec3 v;
    for (int c = 0; c < 3; ++c) {
      if (!a[c].is_number() || !std::isfinite(a[c].get<double>()))
        return error("\"" + k + "\" has NaN, Inf or a non-number");
      v[c] = a[c];
    }
    return v;
  }
  Result<std::optional<Vec3>> optional_vec3(const json& o, const std::string& k) const {
    if (!o.contains(k)) return std::optional<Vec3>();
    auto v = vec3(o, k);
    if (!v) return v;
    return std::optional<Vec3>(*v);
  }
  // A point: exactly one of "vertex", "landmark", "near".
  Result<PointRef> point(const json& o) const {
    const int n = int(o.contains("vertex")) + int(o.contains("landmark")) + int(o.contains("near"));
    if (n != 1) return error("give exactly one of \"vertex\", \"landmark\", \"near\"");
    PointRef p;
    if (o.contains("vertex")) {
      if (!o["vertex"].is_number_integer()) return error("\"vertex\" must be an integer");
      const long long v = o["vertex"].get<long long>();
      if (v < INT_MIN || v > INT_MAX) return error("vertex " + std::to_string(v) + " out of range");
      p.vertex = int(v);
    } else if (o.contains("landmark")) {
      if (!o["landmark"].is_string()) return error("\"landmark\" must be a name");
      p.landmark = o["landmark"].get<std::string>();
    } else {
      auto x = vec3(o, "near");
      if (!x) return x;
      p.near = *x;
    }
    return p;
  }
  Status radii(const json& o, double* inner, double* outer) const {
    auto a = number(o, "inner", 15, false);
    if (!a) return a;
    auto b = number(o, "outer", 40, false);
    if (!b) return b;
    *inner = *a;
    *outer = *b;
    return Ok{};
  }
  Result<View> view(const json& jv) const {
    View v;
    if (auto st = known_fields(jv, {"eye", "target", "up", "fov_deg", "width", "height"}, "view field"); !st) return st;
    for (auto [k, dst] : {std::pair<const char*, Vec3*>{"eye", &v.eye}, {"target", &v.target}, {"up", &v.up}})
      if (jv.contains(k)) {
        auto x = vec3(jv, k);
        if (!x) return x;
        *dst = *x;
      }
    auto fov = number(jv, "fov_deg", v.fov_deg, false);
    auto w = number(jv, "width", v.width, false), h = number(jv, "height", v.height, false);
    if (!fov || !w || !h) return !fov ? fov : !w ? w : h;
    if (*fov <= 0 || *fov >= 180 || *w < 1 || *h < 1)
      return error("view needs 0 < fov_deg < 180 and width, height >= 1");
    if (*w > 1e6 || *h > 1e6) return error("view width and height must be at most 1e6 pixels");
    v.fov_deg = *fov;
    v.width = int(*w);
    v.height = int(*h);
    return v;
  }

 private:
  std::string where_;
};

Result<EditOp> read_drag(const json& j, const Reader& in) {
  ops::Drag d;
  auto p = in.point(j);
  if (!p) return p;
  d.point = *p;
  if (j.contains("to") == j.contains("by")) return in.error("give exactly one of \"to\" and \"by\"");
  auto to = in.optional_vec3(j, "to"), by = in.optional_vec3(j, "by");
  if (!to) return to;
  if (!by) return by;
  d.to = *to;
  d.by = *by;
  if (auto st = in.radii(j, &d.inner, &d.outer); !st) return st;
  return EditOp(d);
}

Result<EditOp> read_drag2d(const json& j, const Reader& in) {
  ops::Drag2d d;
  auto p = in.point(j);
  if (!p) return p;
  d.point = *p;
  if (!j.contains("view") || !j["view"].is_object())
    return in.error("needs \"view\": {eye, target, up, fov_deg, width, height}");
  auto v = in.view(j["view"]);
  if (!v) return v;
  d.view = *v;
  const json* px = j.contains("to_px") ? &j["to_px"] : nullptr;
  if (!px || !px->is_array() || px->size() != 2 || !(*px)[0].is_number() || !(*px)[1].is_number() ||
      !std::isfinite((*px)[0].get<double>()) || !std::isfinite((*px)[1].get<double>()))
    return in.error("needs \"to_px\": [u, v] (finite numbers)");
  d.to_px = {(*px)[0].get<double>(), (*px)[1].get<double>()};
  if (auto st = in.radii(j, &d.inner, &d.outer); !st) return st;
  return EditOp(d);
}

Result<EditOp> read_semantic(const json& j, const Reader& in) {
  ops::Semantic s;
  if (!j.contains("feature") || !j["feature"].is_string()) return in.error("needs \"feature\"");
  s.feature = j["feature"];
  auto value = in.number(j, "value", 0, true);
  if (!value) return value;
  s.value = *value;
  if (j.contains("region")) {
    const json& jr = j["region"];
    if (!jr.is_object()) return in.error("\"region\" must be {vertex|landmark|near, inner, outer}");
    if (auto st = in.known_fields(jr, {"vertex", "landmark", "near", "inner", "outer"}, "region field"); !st) return st;
    ops::SemanticRegion r;
    auto c = in.point(jr);
    if (!c) return c;
    r.center = *c;
    if (auto st = in.radii(jr, &r.inner, &r.outer); !st) return st;
    s.region = r;
  }
  return EditOp(s);
}

Result<EditOp> read_bone(const json& j, const Reader& in) {
  ops::Bone b;
  if (!j.contains("bone") || !j["bone"].is_string() || (j["bone"] != "skull" && j["bone"] != "jaw"))
    return in.error("\"bone\" must be \"skull\" or \"jaw\"");
  b.bone = j["bone"] == "skull" ? 0 : 1;
  if (!j.contains("pc") || !j["pc"].is_number_integer()) return in.error("needs \"pc\": INDEX");
  const long long pc = j["pc"].get<long long>();
  if (pc < 0 || pc > INT_MAX) return in.error("pc " + std::to_string(pc) + " out of range");
  b.pc = int(pc);
  auto value = in.number(j, "value", 0, true);
  if (!value) return value;
  b.value = *value;
  return EditOp(b);
}

Result<EditOp> read_bone_move(const json& j, const Reader& in) {
  ops::BoneMove b;
  if (!j.contains("bone") || j["bone"] != "jaw") return in.error("only \"bone\": \"jaw\" moves");
  auto t = in.optional_vec3(j, "translate"), r = in.optional_vec3(j, "rotate_deg");
  if (!t) return t;
  if (!r) return r;
  b.translate = t->value_or(Vec3::Zero());
  b.rotate_deg = r->value_or(Vec3::Zero());
  return EditOp(b);
}

Result<EditOp> read_random(const json& j, const Reader& in) {
  auto seed = in.number(j, "seed", 1, false);
  auto scale = in.number(j, "scale", 1, false);
  if (!seed) return seed;
  if (!scale) return scale;
  if (*scale < 0 || *seed < 0 || *seed > 9007199254740992.0) return in.error("seed and scale must be >= 0");
  return EditOp(ops::Random{uint64_t(*seed), *scale});
}

Result<EditOp> read_op(const std::string& kind, const json& j, const Reader& in) {
  if (kind == "mode") {
    if (!j.contains("mode") || !j["mode"].is_string()) return in.error("needs \"mode\": direct|semantic|anatomical");
    auto m = parse_mode(j["mode"]);
    if (!m) return in.error(m.error());
    return EditOp(ops::Mode{*m});
  }
  if (kind == "drag") return read_drag(j, in);
  if (kind == "drag2d") return read_drag2d(j, in);
  if (kind == "semantic") return read_semantic(j, in);
  if (kind == "bone") return read_bone(j, in);
  if (kind == "bone_move") return read_bone_move(j, in);
  if (kind == "symmetry" || kind == "bones_follow") {
    if (!j.contains("on") || !j["on"].is_boolean()) return in.error("needs \"on\": true|false");
    const bool on = j["on"].get<bool>();
    return kind == "symmetry" ? EditOp(ops::Symmetry{on}) : EditOp(ops::BonesFollow{on});
  }
  if (kind == "random") return read_random(j, in);
  if (kind == "bake") return EditOp(ops::Bake{});
  if (kind == "undo") return EditOp(ops::Undo{});
  return EditOp(ops::Redo{});
}

std::string named(const std::string& where, const std::string& name) {
  return where.empty() ? name : where + " (" + name + ")";
}

json vec_json(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

void point_json(const PointRef& p, json* j) {
  if (p.vertex) (*j)["vertex"] = *p.vertex;
  if (p.landmark) (*j)["landmark"] = *p.landmark;
  if (p.near) (*j)["near"] = vec_json(*p.near);
}

Status check_point(const PointRef& p, const Model& model, const Reader& in) {
  if (p.vertex && (*p.vertex < 0 || *p.vertex >= int(model.mean_face.size())))
    return in.error("vertex " + std::to_string(*p.vertex) + " out of range (the model has " +
                    std::to_string(model.mean_face.size()) + ")");
  if (p.landmark && !model.landmarks.count(*p.landmark)) return in.error("unknown landmark '" + *p.landmark + "'");
  if (p.near && !p.near->allFinite()) return in.error("\"near\" has NaN, Inf or a non-number");
  return Ok{};
}

Status check_radii(double inner, double outer, const Reader& in) {
  if (!std::isfinite(inner) || !std::isfinite(outer) || inner < 0 || outer <= inner)
    return in.error("needs 0 <= inner < outer");
  return Ok{};
}

// For messages: "1e+308", not an int conversion that such a value would overflow.
std::string millimetres(double d) {
  char s[32];
  std::snprintf(s, sizeof s, "%.4g", d);
  return s;
}

// The bounds of what an op may ask for (docs/design.md#edit-ops): anything farther than a few
// head sizes is a typo or hostile input, never a face, and would only drive the solve into
// overflow. The head size is the diagonal of the model's mean face bounds (373 mm on the stand-in).
struct Bounds {
  Vec3 centre;
  double reach;  // mm from the centre: kHeads head sizes
  explicit Bounds(const Model& m) {
    Vec3 lo, hi;
    bounds(m.mean_face, &lo, &hi);
    centre = 0.5 * (lo + hi);
    reach = kHeads * (hi - lo).norm();
  }
  static constexpr double kHeads = 3;
  Status position(const Vec3& x, const char* what, const Reader& in) const {
    if ((x - centre).norm() > reach)
      return in.error(std::string(what) + " is " + millimetres((x - centre).norm()) + " mm from the head (at most " +
                      millimetres(reach) + ": 3 head sizes)");
    return Ok{};
  }
  Status length(double d, const char* what, const Reader& in) const {
    if (d > reach) return in.error(std::string(what) + " longer than 3 head sizes (" + millimetres(reach) + " mm)");
    return Ok{};
  }
};

Status check_magnitude(double value, double limit, const char* what, const Reader& in) {
  if (std::abs(value) <= limit) return Ok{};
  char bound[32];
  std::snprintf(bound, sizeof bound, "%g", limit);
  return in.error(std::string(what) + " out of range (at most " + bound + " in magnitude)");
}

}  // namespace

const char* edit_op_name(const EditOp& op) {
  switch (op.index()) {
    case 0: return "mode";
    case 1: return "drag";
    case 2: return "drag2d";
    case 3: return "semantic";
    case 4: return "bone";
    case 5: return "bone_move";
    case 6: return "bake";
    case 7: return "symmetry";
    case 8: return "undo";
    case 9: return "redo";
    case 10: return "random";
    case 11: return "bones_follow";
  }
  return "?";
}

Result<EditOp> edit_op_from_json(const json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("op") || !j["op"].is_string()) return fail(where + ": needs \"op\": NAME");
  const std::string kind = j["op"];
  auto spec = op_fields().find(kind);
  if (spec == op_fields().end()) return fail(where + ": unknown op '" + kind + "'");
  const Reader in(named(where, kind));
  if (auto st = in.known_fields(j, spec->second, "field"); !st) return st;
  return read_op(kind, j, in);
}

json edit_op_to_json(const EditOp& op) {
  json j = {{"op", edit_op_name(op)}};
  if (auto* o = std::get_if<ops::Mode>(&op)) j["mode"] = mode_name(o->mode);
  if (auto* o = std::get_if<ops::Drag>(&op)) {
    point_json(o->point, &j);
    if (o->to) j["to"] = vec_json(*o->to);
    if (o->by) j["by"] = vec_json(*o->by);
    j["inner"] = o->inner;
    j["outer"] = o->outer;
  }
  if (auto* o = std::get_if<ops::Drag2d>(&op)) {
    point_json(o->point, &j);
    j["view"] = {{"eye", vec_json(o->view.eye)}, {"target", vec_json(o->view.target)},
                 {"up", vec_json(o->view.up)},   {"fov_deg", o->view.fov_deg},
                 {"width", o->view.width},       {"height", o->view.height}};
    j["to_px"] = {o->to_px.x(), o->to_px.y()};
    j["inner"] = o->inner;
    j["outer"] = o->outer;
  }
  if (auto* o = std::get_if<ops::Semantic>(&op)) {
    j["feature"] = o->feature;
    j["value"] = o->value;
    if (o->region) {
      json r = {{"inner", o->region->inner}, {"outer", o->region->outer}};
      point_json(o->region->center, &r);
      j["region"] = r;
    }
  }
  if (auto* o = std::get_if<ops::Bone>(&op))
    j.update({{"bone", o->bone == 0 ? "skull" : "jaw"}, {"pc", o->pc}, {"value", o->value}});
  if (auto* o = std::get_if<ops::BoneMove>(&op))
    j.update({{"bone", "jaw"}, {"translate", vec_json(o->translate)}, {"rotate_deg", vec_json(o->rotate_deg)}});
  if (auto* o = std::get_if<ops::Symmetry>(&op)) j["on"] = o->on;
  if (auto* o = std::get_if<ops::BonesFollow>(&op)) j["on"] = o->on;
  if (auto* o = std::get_if<ops::Random>(&op)) j.update({{"seed", o->seed}, {"scale", o->scale}});
  return j;
}

namespace {

Status check_drag(const ops::Drag& o, const Model& model, const Bounds& b, const Reader& in) {
  if (auto st = check_point(o.point, model, in); !st) return st;
  if (o.to.has_value() == o.by.has_value()) return in.error("give exactly one of \"to\" and \"by\"");
  if (!(o.to ? *o.to : *o.by).allFinite()) return in.error("the target must be finite");
  if (auto st = o.to ? b.position(*o.to, "the target", in) : b.length(o.by->norm(), "\"by\"", in); !st) return st;
  if (auto st = check_radii(o.inner, o.outer, in); !st) return st;
  return b.length(o.outer, "the region", in);
}

Status check_drag2d(const ops::Drag2d& o, const Model& model, const Bounds& b, const Reader& in) {
  if (auto st = check_point(o.point, model, in); !st) return st;
  const View& v = o.view;
  if (!o.to_px.allFinite() || v.width < 1 || v.height < 1 || !(v.fov_deg > 0 && v.fov_deg < 180) ||
      !v.eye.allFinite() || !v.target.allFinite() || !v.up.allFinite() || (v.eye - v.target).norm() == 0 ||
      (v.target - v.eye).cross(v.up).norm() == 0)
    return in.error("the view or the pixel is invalid");
  // A pixel more than a view's size outside the view is not something a user pointed at.
  if (std::abs(o.to_px.x() - 0.5 * v.width) > 1.5 * v.width || std::abs(o.to_px.y() - 0.5 * v.height) > 1.5 * v.height)
    return in.error("\"to_px\" is more than a view's size outside the view");
  if (auto st = b.position(v.eye, "the view's eye", in); !st) return st;
  if (auto st = check_radii(o.inner, o.outer, in); !st) return st;
  return b.length(o.outer, "the region", in);
}

Status check_semantic(const ops::Semantic& o, const Model& model, const Bounds& b, const Reader& in) {
  const SemanticDirection* d = nullptr;
  for (const auto& s : model.semantics)
    if (s.name == o.feature) d = &s;
  if (!d) return in.error("unknown feature '" + o.feature + "' (age, bmi, gender, african, asian, caucasian)");
  if (!std::isfinite(o.value)) return in.error("\"value\" must be a finite number");
  // Three times the corpus' range of the feature: far past any face the corpus supports.
  if (auto st = check_magnitude(o.value, 3 * std::max(d->hi - d->lo, 1e-9), "\"value\"", in); !st) return st;
  if (!o.region) return Ok{};
  if (auto st = check_point(o.region->center, model, in); !st) return st;
  if (auto st = check_radii(o.region->inner, o.region->outer, in); !st) return st;
  return b.length(o.region->outer, "the region", in);
}

Status check_bone(const ops::Bone& o, const Model& model, const Reader& in) {
  if (o.bone != 0 && o.bone != 1) return in.error("\"bone\" must be \"skull\" or \"jaw\"");
  const long modes = (o.bone == 0 ? model.skull : model.jaw).variance.size();
  if (o.pc < 0 || o.pc >= modes)
    return in.error("pc " + std::to_string(o.pc) + " out of range (" + std::to_string(modes) + " modes)");
  if (!std::isfinite(o.value)) return in.error("\"value\" must be a finite number");
  return check_magnitude(o.value, 5, "\"value\" (standard deviations)", in);
}

Status check_bone_move(const ops::BoneMove& o, const Bounds& b, const Reader& in) {
  if (!o.translate.allFinite() || !o.rotate_deg.allFinite()) return in.error("NaN or Inf");
  if (auto st = b.length(o.translate.norm(), "\"translate\"", in); !st) return st;
  return check_magnitude(o.rotate_deg.cwiseAbs().maxCoeff(), 180, "\"rotate_deg\"", in);
}

}  // namespace

Status validate_edit_op(const EditOp& op, const Model& model, const std::string& where) {
  const Reader in(named(where, edit_op_name(op)));
  const Bounds b(model);
  // An EditMode made from an integer (a binding's) can be none of the three: it would be
  // applied with no weights of its own and written to a session as "?", which no reader accepts.
  if (auto* o = std::get_if<ops::Mode>(&op); o && !parse_mode(mode_name(o->mode)))
    return in.error("unknown mode " + std::to_string(int(o->mode)) + " (direct, semantic, anatomical)");
  if (auto* o = std::get_if<ops::Drag>(&op)) return check_drag(*o, model, b, in);
  if (auto* o = std::get_if<ops::Drag2d>(&op)) return check_drag2d(*o, model, b, in);
  if (auto* o = std::get_if<ops::Semantic>(&op)) return check_semantic(*o, model, b, in);
  if (auto* o = std::get_if<ops::Bone>(&op)) return check_bone(*o, model, in);
  if (auto* o = std::get_if<ops::BoneMove>(&op)) return check_bone_move(*o, b, in);
  if (auto* o = std::get_if<ops::Random>(&op)) {
    if (!std::isfinite(o->scale) || o->scale < 0) return in.error("seed and scale must be >= 0");
    return check_magnitude(o->scale, 5, "\"scale\"", in);
  }
  return Ok{};
}

Result<EditOp> read_edit_op(const json& j, const Model& model, const std::string& where) {
  auto op = edit_op_from_json(j, where);
  if (!op) return op;
  if (auto st = validate_edit_op(*op, model, where); !st) return st;
  return op;
}

}  // namespace facesculpt
