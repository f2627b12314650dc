#include "corpus/makehuman_body.h"

#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "atomic_output.h"
#include "corpus/subject_draw.h"
#include "obj_io.h"
#include "target_io.h"

namespace facesculpt {
namespace {

const char* const kGender[2] = {"female", "male"};
const char* const kAge[4] = {"baby", "child", "young", "old"};
const char* const kWeight[3] = {"minweight", "averageweight", "maxweight"};

Result<nlohmann::json> read_json(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return fail(path.string() + ": cannot open file");
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return fail(path.string() + ": not valid JSON");
  return j;
}

std::string read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// The skeleton: joints at the mean of their base.obj vertices, bones ordered parents first (by
// name among siblings, so that the order does not depend on the file's).
Status add_skeleton(const std::filesystem::path& path, const std::vector<Vec3>& base_V, CharacterRig* rig,
                    std::vector<std::vector<int>>* joint_vertices) {
  auto j = read_json(path);
  if (!j) return j;
  const std::string where = path.string() + ": ";
  if (!j->contains("bones") || !j->contains("joints")) return fail(where + "needs 'bones' and 'joints'");
  std::map<std::string, int> joint;
  for (const auto& [name, list] : j->at("joints").items()) {
    if (!list.is_array() || list.empty()) return fail(where + "joint " + name + " has no vertices");
    Vec3 p = Vec3::Zero();
    std::vector<int> vs;
    for (const auto& v : list) {
      if (!v.is_number_integer() || v.get<int>() < 0 || v.get<int>() >= static_cast<int>(base_V.size()))
        return fail(where + "joint " + name + ": vertex out of range");
      vs.push_back(v.get<int>());
      p += base_V[v.get<int>()] / static_cast<double>(list.size());
    }
    joint[name] = static_cast<int>(rig->joints.size());
    rig->joint_names.push_back(name);
    rig->joints.push_back(p);
    joint_vertices->push_back(std::move(vs));
  }
  std::map<std::string, nlohmann::json> bones;
  for (const auto& [name, b] : j->at("bones").items()) bones[name] = b;
  std::map<std::string, int> placed;
  while (placed.size() < bones.size()) {
    const size_t before = placed.size();
    for (const auto& [name, b] : bones) {
      if (placed.count(name)) continue;
      const std::string parent =
          b.value("parent", nlohmann::json()).is_string() ? b.at("parent").get<std::string>() : "";
      if (!parent.empty() && !placed.count(parent)) {
        if (!bones.count(parent)) return fail(where + "bone " + name + ": unknown parent " + parent);
        continue;
      }
      SkeletonBone s;
      s.name = name;
      s.parent = parent.empty() ? -1 : placed[parent];
      for (auto [key, out] : {std::pair<const char*, int*>{"head", &s.head}, {"tail", &s.tail}}) {
        const std::string jn = b.value(key, std::string());
        if (!joint.count(jn)) return fail(where + "bone " + name + ": unknown " + key + " joint '" + jn + "'");
        *out = joint[jn];
      }
      placed[name] = static_cast<int>(rig->bones.size());
      rig->bones.push_back(std::move(s));
    }
    if (placed.size() == before) return fail(where + "the bones' parents form a cycle");
  }
  return Ok{};
}

// The body's weights of each bone (MakeHuman's weights also cover helper geometry: dropped).
Status add_weights(const std::filesystem::path& path, int body_count, CharacterRig* rig) {
  auto j = read_json(path);
  if (!j) return j;
  if (!j->contains("weights") || !j->at("weights").is_object()) return fail(path.string() + ": needs 'weights'");
  rig->weights.assign(rig->bones.size(), {});
  for (const auto& [name, list] : j->at("weights").items()) {
    const int b = bone_index(*rig, name);
    if (b < 0) return fail(path.string() + ": weights for unknown bone " + name);
    std::map<int, double> w;
    for (const auto& e : list) {
      if (!e.is_array() || e.size() != 2 || !e[0].is_number_integer() || !e[1].is_number())
        return fail(path.string() + ": bone " + name + ": entries must be [vertex, weight]");
      const int v = e[0].get<int>();
      const double x = e[1].get<double>();
      if (!(x >= 0 && x <= 1)) return fail(path.string() + ": bone " + name + ": weight out of [0, 1]");
      if (v >= 0 && v < body_count && x > 0) w[v] += x;
    }
    for (auto [v, x] : w) {
      rig->weights[b].vertex.push_back(v);
      rig->weights[b].weight.push_back(x);
    }
  }
  return Ok{};
}

Status add_macro_targets(const std::filesystem::path& dir, int base_count, int body_count,
                         const std::vector<std::vector<int>>& joint_vertices, CharacterRig* rig) {
  auto add = [&](const std::string& name, int e, int g, int a, int w) -> Status {
    const auto path = dir / (name + ".target.gz");
    auto t = read_target(std::filesystem::exists(path) ? path : dir / (name + ".target"), base_count);
    if (!t) return t;
    MacroTarget m;
    m.name = name;
    m.ethnicity = e;
    m.gender = g;
    m.age = a;
    m.body_weight = w;
    std::vector<Vec3> all(base_count, Vec3::Zero());
    for (const TargetOffset& o : *t) all[o.vertex] += o.delta * kDecimetreToMm;
    for (int v = 0; v < body_count; ++v)
      if (all[v] != Vec3::Zero()) m.vertex.push_back(v), m.delta.push_back(all[v]);
    for (const auto& vs : joint_vertices) {
      Vec3 d = Vec3::Zero();
      for (int v : vs) d += all[v] / static_cast<double>(vs.size());
      m.joint_delta.push_back(d);
    }
    rig->macro.push_back(std::move(m));
    return Ok{};
  };
  for (int g = 0; g < 2; ++g)
    for (int a = 0; a < 4; ++a) {
      for (int e = 0; e < 3; ++e)
        if (auto st = add(std::string(ethnicity_name(e)) + "-" + kGender[g] + "-" + kAge[a], e, g, a, 1); !st)
          return st;
      for (int w = 0; w < 3; ++w)
        if (auto st = add(std::string("universal-") + kGender[g] + "-" + kAge[a] + "-averagemuscle-" + kWeight[w], -1,
                          g, a, w);
            !st)
          return st;
    }
  return Ok{};
}

// MakeHuman's proxy file: after `verts 0`, one line per proxy vertex. This proxy binds each
// vertex to one base.obj vertex, which must be a vertex of one of the eye helpers.
Status add_eyes(const std::filesystem::path& dir, const MakeHumanHead& head, CharacterRig* rig) {
  const auto clo = dir / "low-poly/low-poly.mhclo";
  std::ifstream in(clo);
  if (!in) return fail(clo.string() + ": cannot open file");
  std::string line, obj_name, material;
  std::vector<int> bound;
  bool verts = false;
  for (int lineno = 1; std::getline(in, line); ++lineno) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    if (verts) {
      std::vector<double> x;
      for (double d; ss >> d;) x.push_back(d);
      if (x.size() != 1 || x[0] < 0 || x[0] >= static_cast<double>(head.base_V.size()))
        return fail(clo.string() + ":" + std::to_string(lineno) +
                    ": only proxy vertices bound to one base vertex are supported");
      bound.push_back(static_cast<int>(x[0]));
      continue;
    }
    std::string key;
    ss >> key;
    if (key == "obj_file") ss >> obj_name;
    else if (key == "material") ss >> material;
    else if (key == "verts") verts = true;
  }
  if (obj_name.empty() || material.empty()) return fail(clo.string() + ": needs obj_file and material");
  // The proxy's polygons and per-vertex texture coordinates (one per vertex in this proxy).
  const auto obj = dir / "low-poly" / obj_name;
  std::ifstream o(obj);
  if (!o) return fail(obj.string() + ": cannot open file");
  std::vector<Vec2> vt;
  int nv = 0;
  std::vector<std::vector<std::pair<int, int>>> corners;
  for (int lineno = 1; std::getline(o, line); ++lineno) {
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    if (key == "v") ++nv;
    else if (key == "vt") {
      Vec2 t;
      if (!(ss >> t[0] >> t[1])) return fail(obj.string() + ":" + std::to_string(lineno) + ": malformed vt");
      vt.push_back(t);
    } else if (key == "f") {
      std::vector<std::pair<int, int>> f;
      for (std::string tok; ss >> tok;) {
        int v = 0, t = 0;
        if (std::sscanf(tok.c_str(), "%d/%d", &v, &t) != 2 || v < 1 || t < 1)
          return fail(obj.string() + ":" + std::to_string(lineno) + ": face corners need v/vt");
        f.push_back({v - 1, t - 1});
      }
      corners.push_back(std::move(f));
    }
  }
  if (nv != static_cast<int>(bound.size()))
    return fail(clo.string() + ": binds " + std::to_string(bound.size()) + " vertices, " + obj.string() + " has " +
                std::to_string(nv));
  EyeProxy& eyes = rig->eyes;
  eyes.uv.assign(nv, Vec2::Zero());
  std::vector<int> uv_of(nv, -1);
  for (const auto& f : corners) {
    std::vector<int> p;
    for (auto [v, t] : f) {
      if (v >= nv || t >= static_cast<int>(vt.size())) return fail(obj.string() + ": face index out of range");
      if (uv_of[v] >= 0 && vt[uv_of[v]] != vt[t]) return fail(obj.string() + ": a vertex with two texture coordinates");
      uv_of[v] = t;
      eyes.uv[v] = vt[t];
      p.push_back(v);
    }
    eyes.F.push_back(std::move(p));
  }
  for (int b : bound) {
    bool found = false;
    for (const HelperMesh& h : head.helpers) {
      if (h.name != "eye_l" && h.name != "eye_r") continue;
      for (size_t i = 0; i < h.V.size() && !found; ++i)
        if (h.V[i] == head.base_V[b]) {
          eyes.helper.push_back(h.name);
          eyes.local.push_back(static_cast<int>(i));
          found = true;
        }
    }
    if (!found) return fail(clo.string() + ": base vertex " + std::to_string(b) + " is not an eye helper's");
  }
  // The texture the proxy's material names.
  std::ifstream mat(dir / "low-poly" / material);
  if (!mat) return fail((dir / "low-poly" / material).string() + ": cannot open file");
  std::string texture;
  while (std::getline(mat, line)) {
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    if (key == "diffuseTexture") ss >> texture;
  }
  if (texture.empty()) return fail((dir / "low-poly" / material).string() + ": no diffuseTexture");
  const auto png = (dir / "low-poly" / material).parent_path() / texture;
  eyes.texture_png = read_bytes(png);
  if (eyes.texture_png.size() < 8 || eyes.texture_png.compare(1, 3, "PNG") != 0)
    return fail(png.string() + ": not a PNG file");
  return Ok{};
}

nlohmann::ordered_json vec(const Vec3& v) { return nlohmann::ordered_json::array({v.x(), v.y(), v.z()}); }

}  // namespace

Result<CharacterRig> load_makehuman_character(const std::filesystem::path& data_dir, const MakeHumanHead& head,
                                              const nlohmann::json& config) {
  const auto mh = data_dir / "makehuman";
  CharacterRig rig;
  const int body_count = static_cast<int>(head.body_uv.size());
  if (body_count == 0) return fail((mh / "3dobjs/base.obj").string() + ": no body vertices");
  rig.body.assign(head.base_V.begin(), head.base_V.begin() + body_count);
  rig.body_faces = head.body_F;
  rig.body_uv = head.body_uv;
  rig.face_body = head.base_index;
  std::vector<std::vector<int>> joint_vertices;
  if (auto st = add_skeleton(mh / "rigs/default.mhskel", head.base_V, &rig, &joint_vertices); !st) return st;
  if (auto st = add_weights(mh / "rigs/default_weights.mhw", body_count, &rig); !st) return st;
  if (auto st = add_macro_targets(mh / "targets/macrodetails", static_cast<int>(head.base_V.size()), body_count,
                                  joint_vertices, &rig);
      !st)
    return st;
  try {
    const auto& B = config.at("bmi_targets");
    rig.reference_bmi = B.at("reference_bmi").get<double>();
    rig.weight_per_bmi = B.at("universal_weight_per_unit").get<double>();
  } catch (const nlohmann::json::exception& e) {
    return fail(std::string("corpus configuration: bmi_targets: ") + e.what());
  }
  if (auto st = add_eyes(mh / "eyes", head, &rig); !st) return st;
  return rig;
}

Status write_character(const std::filesystem::path& dir, const CharacterRig& rig) {
  const auto out = dir / "character";
  std::error_code ec;
  std::filesystem::create_directories(out / "macro", ec);
  if (ec) return fail("cannot create " + (out / "macro").string() + ": " + ec.message());
  nlohmann::ordered_json j;
  j["format"] = "facesculpt-character";
  j["format_version"] = 1;
  j["units"] = "mm";
  j["body"] = "body.obj";
  j["body_uv"] = "body_uv.txt";
  j["face_body_index"] = rig.face_body;
  nlohmann::ordered_json joints = nlohmann::ordered_json::array();
  for (size_t k = 0; k < rig.joints.size(); ++k)
    joints.push_back({{"name", rig.joint_names[k]}, {"position", vec(rig.joints[k])}});
  j["joints"] = joints;
  nlohmann::ordered_json bones = nlohmann::ordered_json::array();
  for (size_t b = 0; b < rig.bones.size(); ++b) {
    const SkeletonBone& s = rig.bones[b];
    nlohmann::ordered_json w = nlohmann::ordered_json::array();
    for (size_t k = 0; k < rig.weights[b].vertex.size(); ++k)
      w.push_back({rig.weights[b].vertex[k], rig.weights[b].weight[k]});
    bones.push_back({{"name", s.name}, {"parent", s.parent}, {"head", s.head}, {"tail", s.tail}, {"weights", w}});
  }
  j["bones"] = bones;
  nlohmann::ordered_json macro = nlohmann::ordered_json::array();
  for (const MacroTarget& m : rig.macro) {
    nlohmann::ordered_json jd = nlohmann::ordered_json::array();
    for (const Vec3& d : m.joint_delta) jd.push_back(vec(d));
    macro.push_back({{"name", m.name},
                     {"ethnicity", m.ethnicity},
                     {"gender", m.gender},
                     {"age", m.age},
                     {"body_weight", m.body_weight},
                     {"file", "macro/" + m.name + ".target"},
                     {"joint_delta", jd}});
    std::string text;
    char buf[128];
    for (size_t k = 0; k < m.vertex.size(); ++k) {
      std::snprintf(buf, sizeof buf, "%d %.5f %.5f %.5f\n", m.vertex[k], m.delta[k].x(), m.delta[k].y(),
                    m.delta[k].z());
      text += buf;
    }
    if (auto st = write_file_atomic(out / "macro" / (m.name + ".target"), text); !st) return st;
  }
  j["macro"] = macro;
  j["bmi"] = {{"reference_bmi", rig.reference_bmi}, {"weight_per_unit", rig.weight_per_bmi}};
  j["eyes"] = {{"faces", rig.eyes.F}, {"helper", rig.eyes.helper}, {"local", rig.eyes.local}, {"texture", "eyes.png"}};
  nlohmann::ordered_json uv = nlohmann::ordered_json::array();
  for (const Vec2& t : rig.eyes.uv) uv.push_back({t.x(), t.y()});
  j["eyes"]["uv"] = uv;
  std::string body_uv;
  char buf[64];
  for (const Vec2& t : rig.body_uv) {
    std::snprintf(buf, sizeof buf, "%.6f %.6f\n", t.x() + 0.0, t.y() + 0.0);
    body_uv += buf;
  }
  if (auto st = write_file_atomic(out / "body_uv.txt", body_uv); !st) return st;
  if (auto st = write_file_atomic(out / "body.obj",
                                  obj_text({rig.body, rig.body_faces}, "hm08 body at rest, mm, head frame"));
      !st)
    return st;
  if (auto st = write_file_atomic(out / "eyes.png", rig.eyes.texture_png); !st) return st;
  return write_file_atomic(out / "rig.json", j.dump() + "\n");
}

}  // namespace facesculpt
