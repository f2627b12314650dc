#include "model/corpus_reader.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "model/character_reader.h"
#include "obj_io.h"

namespace facesculpt {
namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string cell; std::getline(ss, cell, ',');) out.push_back(cell);
  return out;
}

Result<double> number(const std::string& s, const std::string& where) {
  char* end = nullptr;
  double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !std::isfinite(v)) return fail(where + ": '" + s + "' is not a number");
  return v;
}

// The optional parts that corpus.json names: the face's texture coordinates, the expressions and
// the helpers.
Status read_template_extras(const std::filesystem::path& dir, const nlohmann::json& meta, CorpusData* c) {
  const auto meta_path = dir / "corpus.json";
  try {
    if (meta.contains("face_uv")) {
      auto uv = read_uvs(dir / meta.at("face_uv").get<std::string>(), c->subjects[0].face.size());
      if (!uv) return fail(uv.error());
      c->face_uv = std::move(*uv);
    }
    if (meta.contains("expressions")) {
      auto ex = read_expressions(dir / meta.at("expressions").get<std::string>(), c->subjects[0].face.size());
      if (!ex) return ex;
      c->expressions = std::move(*ex);
    }
    if (meta.contains("character")) {
      auto rig = read_character(dir / meta.at("character").get<std::string>(), c->subjects[0].face.size());
      if (!rig) return rig;
      c->character = std::move(*rig);
    }
    if (!meta.contains("helpers")) return Ok{};
    for (const auto& h : meta.at("helpers")) {
      HelperMesh m;
      m.name = h.at("name").get<std::string>();
      const std::string follows = h.at("follows").get<std::string>();
      if (follows != "skin" && follows != "jaw" && follows != "skull")
        return fail(meta_path.string() + ": helper " + m.name + ": follows must be skin, skull or jaw");
      m.bone = follows == "jaw" ? kFollowsJaw : follows == "skull" ? kFollowsSkull : kFollowsSkin;
      auto mesh = read_obj(dir / h.at("mesh").get<std::string>());
      if (!mesh) return fail(mesh.error());
      m.V = std::move(mesh->V);
      m.F = std::move(mesh->F);
      if (h.contains("uv")) {
        auto uv = read_uvs(dir / h.at("uv").get<std::string>(), m.V.size());
        if (!uv) return fail(uv.error());
        m.uv = std::move(*uv);
      }
      c->helpers.push_back(std::move(m));
    }
  } catch (const nlohmann::json::exception& e) { return fail(meta_path.string() + ": " + e.what()); }
  return Ok{};
}

}  // namespace

// A texture coordinate file: "u v" per line, `expected` lines.
Result<std::vector<Vec2>> read_uvs(const std::filesystem::path& path, size_t expected) {
  std::ifstream in(path);
  if (!in) return fail(path.string() + ": cannot open");
  std::vector<Vec2> uv;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::istringstream ss(line);
    Vec2 t;
    std::string rest;
    if (!(ss >> t[0] >> t[1]) || (ss >> rest) || !std::isfinite(t[0]) || !std::isfinite(t[1]))
      return fail(path.string() + ":" + std::to_string(uv.size() + 1) + ": expected \"u v\"");
    uv.push_back(t);
  }
  if (uv.size() != expected)
    return fail(path.string() + ": " + std::to_string(uv.size()) + " texture coordinates for " +
                std::to_string(expected) + " vertices");
  return uv;
}

Result<CorpusData> read_corpus(const std::filesystem::path& dir, const std::function<void(int, int)>& progress) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return fail("corpus directory " + dir.string() + " does not exist");
  const auto meta_path = dir / "corpus.json";
  std::ifstream meta_in(meta_path);
  if (!meta_in) return fail(meta_path.string() + ": cannot open (not a corpus directory?)");
  nlohmann::json meta = nlohmann::json::parse(meta_in, nullptr, false);
  if (meta.is_discarded() || !meta.is_object()) return fail(meta_path.string() + ": not valid JSON");
  CorpusData c;
  try {
    if (meta.value("units", "") != "mm") return fail(meta_path.string() + ": units must be \"mm\"");
    for (const auto& [name, v] : meta.at("landmarks").items()) c.landmarks[name] = v.get<int>();
  } catch (const nlohmann::json::exception& e) { return fail(meta_path.string() + ": " + e.what()); }

  const auto csv_path = dir / "subjects.csv";
  std::ifstream csv(csv_path);
  if (!csv) return fail(csv_path.string() + ": cannot open");
  std::string line;
  std::getline(csv, line);
  auto header = split_csv(line);
  auto column = [&](const std::string& name) {
    for (size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    return -1;
  };
  const int cid = column("id"), cage = column("age"), cgender = column("gender"), ceth = column("ethnicity"),
            cbmi = column("bmi");
  if (cid < 0 || cage < 0 || cgender < 0 || ceth < 0 || cbmi < 0)
    return fail(csv_path.string() + ": header must have id,age,gender,ethnicity,bmi");
  int lineno = 1;
  while (std::getline(csv, line)) {
    ++lineno;
    if (line.empty()) continue;
    auto cells = split_csv(line);
    const std::string where = csv_path.string() + ":" + std::to_string(lineno);
    if (cells.size() < header.size()) return fail(where + ": expected " + std::to_string(header.size()) + " columns");
    CorpusSubject s;
    s.id = cells[cid];
    auto age = number(cells[cage], where);
    auto bmi = number(cells[cbmi], where);
    if (!age) return fail(age.error());
    if (!bmi) return fail(bmi.error());
    s.age = *age;
    s.bmi = *bmi;
    if (cells[cgender] != "female" && cells[cgender] != "male")
      return fail(where + ": gender must be female or male (got '" + cells[cgender] + "')");
    s.male = cells[cgender] == "male";
    const std::string e = cells[ceth];
    s.ethnicity = e == "african" ? 0 : e == "asian" ? 1 : e == "caucasian" ? 2 : -1;
    if (s.ethnicity < 0) return fail(where + ": ethnicity must be african, asian or caucasian (got '" + e + "')");
    c.subjects.push_back(std::move(s));
  }
  if (c.subjects.empty()) return fail(csv_path.string() + ": no subjects");

  const char* parts[3] = {"face", "skull", "jaw"};
  std::vector<std::vector<int>>* F[3] = {&c.face_F, &c.skull_F, &c.jaw_F};
  for (size_t i = 0; i < c.subjects.size(); ++i) {
    CorpusSubject& s = c.subjects[i];
    std::vector<Vec3>* V[3] = {&s.face, &s.skull, &s.jaw};
    for (int p = 0; p < 3; ++p) {
      const auto path = dir / s.id / (std::string(parts[p]) + ".obj");
      auto m = read_obj(path);
      if (!m) return fail(m.error());
      if (i == 0) {
        *F[p] = m->F;
        try {
          const auto& info = meta.at("parts").at(parts[p]);
          if (info.at("vertices").get<size_t>() != m->V.size() || info.at("faces").get<size_t>() != m->F.size())
            return fail(path.string() + ": vertex/face counts differ from corpus.json");
          char h[32];
          std::snprintf(h, sizeof h, "%016llx",
                        static_cast<unsigned long long>(topology_hash(static_cast<int>(m->V.size()), m->F)));
          if (info.at("topology_hash").get<std::string>() != h)
            return fail(path.string() + ": topology hash differs from corpus.json");
        } catch (const nlohmann::json::exception& e) { return fail(meta_path.string() + ": " + e.what()); }
      } else if (m->F != *F[p] || m->V.size() != (p == 0   ? c.subjects[0].face
                                                  : p == 1 ? c.subjects[0].skull
                                                           : c.subjects[0].jaw)
                                                     .size()) {
        return fail(path.string() + ": topology differs from subject " + c.subjects[0].id);
      }
      *V[p] = std::move(m->V);
    }
    if (progress) progress(static_cast<int>(i) + 1, static_cast<int>(c.subjects.size()));
  }
  for (const auto& [name, v] : c.landmarks)
    if (v < 0 || v >= static_cast<int>(c.subjects[0].face.size()))
      return fail(meta_path.string() + ": landmark " + name + " index out of range");
  if (auto st = read_template_extras(dir, meta, &c); !st) return st;
  return c;
}

}  // namespace facesculpt
