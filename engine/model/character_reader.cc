#include "model/character_reader.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "model/corpus_reader.h"
#include "obj_io.h"
#include "target_io.h"

namespace facesculpt {
namespace {

Vec3 vec3(const nlohmann::json& j) {
  if (!j.is_array() || j.size() != 3) throw nlohmann::json::type_error::create(302, "expected [x, y, z]", &j);
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

bool finite(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

}  // namespace

Status check_character(const CharacterRig& r, size_t face_vertices, const std::string& where) {
  const int nb = static_cast<int>(r.body.size()), nj = static_cast<int>(r.joints.size());
  const int nbone = static_cast<int>(r.bones.size());
  auto in = [](int i, int n) { return i >= 0 && i < n; };
  if (r.body_uv.size() != r.body.size())
    return fail(where + ": body texture coordinates differ in count from its vertices");
  if (r.face_body.size() != face_vertices)
    return fail(where + ": face_body_index has " + std::to_string(r.face_body.size()) + " entries for " +
                std::to_string(face_vertices) + " face vertices");
  for (int v : r.face_body)
    if (!in(v, nb)) return fail(where + ": face_body_index entry out of range");
  for (const auto& f : r.body_faces) {
    if (f.size() < 3) return fail(where + ": body face with fewer than 3 vertices");
    for (int v : f)
      if (!in(v, nb)) return fail(where + ": body face index out of range");
  }
  for (const Vec3& p : r.body)
    if (!finite(p)) return fail(where + ": non-finite body position");
  if (r.joint_names.size() != r.joints.size()) return fail(where + ": joint names differ in count from joints");
  if (r.weights.size() != r.bones.size()) return fail(where + ": weights differ in count from bones");
  for (int b = 0; b < nbone; ++b) {
    const SkeletonBone& s = r.bones[b];
    if (s.parent >= b || s.parent < -1) return fail(where + ": bone " + s.name + ": parent must come before it");
    if (!in(s.head, nj) || !in(s.tail, nj)) return fail(where + ": bone " + s.name + ": joint out of range");
    const BoneWeights& w = r.weights[b];
    if (w.vertex.size() != w.weight.size()) return fail(where + ": bone " + s.name + ": weights differ in count");
    for (size_t k = 0; k < w.vertex.size(); ++k)
      if (!in(w.vertex[k], nb) || !(w.weight[k] > 0 && w.weight[k] <= 1))
        return fail(where + ": bone " + s.name + ": weight entry out of range");
  }
  for (const MacroTarget& m : r.macro) {
    if (m.ethnicity < -1 || m.ethnicity > 2 || !in(m.gender, 2) || !in(m.age, 4) || !in(m.body_weight, 3))
      return fail(where + ": macro target " + m.name + ": role out of range");
    if (m.vertex.size() != m.delta.size() || static_cast<int>(m.joint_delta.size()) != nj)
      return fail(where + ": macro target " + m.name + ": counts differ");
    for (int v : m.vertex)
      if (!in(v, nb)) return fail(where + ": macro target " + m.name + ": vertex out of range");
  }
  const EyeProxy& e = r.eyes;
  const int np = static_cast<int>(e.uv.size());
  if (e.helper.size() != e.uv.size() || e.local.size() != e.uv.size()) return fail(where + ": eyes: counts differ");
  for (const auto& f : e.F)
    for (int v : f)
      if (!in(v, np)) return fail(where + ": eyes: face index out of range");
  for (size_t k = 0; k < e.helper.size(); ++k)
    if ((e.helper[k] != "eye_l" && e.helper[k] != "eye_r") || e.local[k] < 0)
      return fail(where + ": eyes: vertex " + std::to_string(k) + " is not bound to eye_l or eye_r");
  if (!(std::isfinite(r.reference_bmi) && std::isfinite(r.weight_per_bmi)))
    return fail(where + ": bmi mapping not finite");
  const CharacterLabels& l = r.mean;
  for (double x : {l.age, l.gender, l.ethnic[0], l.ethnic[1], l.ethnic[2], l.bmi})
    if (!std::isfinite(x)) return fail(where + ": the mean face's labels are not finite");
  return Ok{};
}

Result<CharacterRig> read_character(const std::filesystem::path& path, size_t face_vertices) {
  std::ifstream in(path);
  if (!in) return fail(path.string() + ": cannot open");
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return fail(path.string() + ": not valid JSON");
  const auto dir = path.parent_path();
  CharacterRig r;
  try {
    if (j.at("format").get<std::string>() != "facesculpt-character" || j.at("format_version").get<int>() != 1)
      return fail(path.string() + ": not a facesculpt-character file of format version 1");
    auto body = read_obj(dir / j.at("body").get<std::string>());
    if (!body) return body;
    r.body = std::move(body->V);
    r.body_faces = std::move(body->F);
    auto uv = read_uvs(dir / j.at("body_uv").get<std::string>(), r.body.size());
    if (!uv) return uv;
    r.body_uv = std::move(*uv);
    r.face_body = j.at("face_body_index").get<std::vector<int>>();
    for (const auto& x : j.at("joints")) {
      r.joint_names.push_back(x.at("name").get<std::string>());
      r.joints.push_back(vec3(x.at("position")));
    }
    for (const auto& b : j.at("bones")) {
      SkeletonBone s{b.at("name").get<std::string>(), b.at("parent").get<int>(), b.at("head").get<int>(),
                     b.at("tail").get<int>()};
      BoneWeights w;
      for (const auto& e : b.at("weights")) {
        w.vertex.push_back(e.at(0).get<int>());
        w.weight.push_back(e.at(1).get<double>());
      }
      r.bones.push_back(std::move(s));
      r.weights.push_back(std::move(w));
    }
    for (const auto& m : j.at("macro")) {
      MacroTarget t;
      t.name = m.at("name").get<std::string>();
      t.ethnicity = m.at("ethnicity").get<int>();
      t.gender = m.at("gender").get<int>();
      t.age = m.at("age").get<int>();
      t.body_weight = m.at("body_weight").get<int>();
      for (const auto& d : m.at("joint_delta")) t.joint_delta.push_back(vec3(d));
      auto offsets = read_target(dir / m.at("file").get<std::string>(), static_cast<int>(r.body.size()));
      if (!offsets) return offsets;
      for (const TargetOffset& o : *offsets) {
        if (!t.vertex.empty() && o.vertex <= t.vertex.back())
          return fail((dir / m.at("file").get<std::string>()).string() + ": vertices must ascend");
        t.vertex.push_back(o.vertex);
        t.delta.push_back(o.delta);
      }
      r.macro.push_back(std::move(t));
    }
    r.reference_bmi = j.at("bmi").at("reference_bmi").get<double>();
    r.weight_per_bmi = j.at("bmi").at("weight_per_unit").get<double>();
    const auto& e = j.at("eyes");
    r.eyes.F = e.at("faces").get<std::vector<std::vector<int>>>();
    r.eyes.helper = e.at("helper").get<std::vector<std::string>>();
    r.eyes.local = e.at("local").get<std::vector<int>>();
    for (const auto& t : e.at("uv")) r.eyes.uv.push_back({t.at(0).get<double>(), t.at(1).get<double>()});
    const auto png = dir / e.at("texture").get<std::string>();
    std::ifstream p(png, std::ios::binary);
    if (!p) return fail(png.string() + ": cannot open");
    r.eyes.texture_png.assign(std::istreambuf_iterator<char>(p), {});
  } catch (const nlohmann::json::exception& e) { return fail(path.string() + ": " + e.what()); }
  if (auto st = check_character(r, face_vertices, path.string()); !st) return st;
  return r;
}

}  // namespace facesculpt
