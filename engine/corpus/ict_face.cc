#include "corpus/ict_face.h"

#include <zlib.h>

#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>

#include "obj_io.h"

namespace facesculpt {
namespace {

constexpr double kCmToMm = 10.0;

// The first `rows` rows of a gzip of little-endian int16 laid out [mode][vertex][xyz] with
// `vertices` vertices per mode, scaled to mm; only the first `keep` vertices of each mode kept.
Result<std::vector<std::vector<Vec3>>> read_deltas(const std::filesystem::path& path, int modes, int vertices, int keep,
                                                   double mm_per_unit) {
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) return fail(path.string() + ": cannot be opened");
  std::vector<std::vector<Vec3>> out(modes, std::vector<Vec3>(keep));
  std::vector<int16_t> row(3 * static_cast<size_t>(vertices));
  const unsigned bytes = static_cast<unsigned>(row.size() * sizeof(int16_t));
  for (int k = 0; k < modes; ++k) {
    if (gzread(f, row.data(), bytes) != static_cast<int>(bytes)) {
      gzclose(f);
      return fail(path.string() + ": ends inside mode " + std::to_string(k) + " (expected " + std::to_string(modes) +
                  " modes of " + std::to_string(vertices) + " vertices)");
    }
    for (int v = 0; v < keep; ++v) out[k][v] = Vec3(row[3 * v], row[3 * v + 1], row[3 * v + 2]) * mm_per_unit;
  }
  char extra;
  const bool trailing = gzread(f, &extra, 1) > 0;
  gzclose(f);
  if (trailing) return fail(path.string() + ": longer than " + std::to_string(modes) + " modes");
  return out;
}

}  // namespace

Result<IctFace> load_ict_face(const std::filesystem::path& dir, bool identity) {
  const auto json_path = dir / "model.json";
  std::ifstream in(json_path);
  if (!in) return fail(json_path.string() + ": cannot be opened");
  nlohmann::json J = nlohmann::json::parse(in, nullptr, false);
  if (J.is_discarded()) return fail(json_path.string() + ": not valid JSON");
  try {
    IctFace ict;
    const int total = J.at("vertices").get<int>();
    const auto& ranges = J.at("vertex_ranges_inclusive");
    const int face_end = ranges.at("face").at(1).get<int>() + 1;
    const int keep = ranges.at("head_and_neck").at(1).get<int>() + 1;
    if (ranges.at("face").at(0).get<int>() != 0 || ranges.at("head_and_neck").at(0).get<int>() != face_end ||
        keep > total)
      return fail(json_path.string() + ": the face and head_and_neck parts are not the first vertices");
    ict.face_vertices = face_end;
    for (const auto& v : J.at("landmarks_68").at("vertices")) ict.landmarks68.push_back(v.get<int>());
    if (ict.landmarks68.size() != 68) return fail(json_path.string() + ": landmarks_68 has not 68 vertices");
    for (int v : ict.landmarks68)
      if (v < 0 || v >= face_end)
        return fail(json_path.string() + ": landmark vertex " + std::to_string(v) + " is not on the face");

    auto obj = read_obj(dir / "neutral.obj");
    if (!obj) return obj;
    if (static_cast<int>(obj->V.size()) != total)
      return fail((dir / "neutral.obj").string() + ": " + std::to_string(obj->V.size()) +
                  " vertices, model.json says " + std::to_string(total));
    ict.skin.V.assign(obj->V.begin(), obj->V.begin() + keep);
    for (Vec3& p : ict.skin.V) p *= kCmToMm;
    for (const auto& f : obj->F) {
      bool inside = true;
      for (int v : f) inside = inside && v < keep;
      if (inside) ict.skin.F.push_back(f);
    }

    const auto& E = J.at("expressions");
    for (const auto& n : E.at("names")) ict.expression_names.push_back(n.get<std::string>());
    const double e_scale = E.at("scale_cm_per_unit").get<double>() * kCmToMm;
    auto ex = read_deltas(dir / E.at("file").get<std::string>(), static_cast<int>(ict.expression_names.size()), total,
                          keep, e_scale);
    if (!ex) return ex;
    ict.expressions = std::move(*ex);
    if (identity) {
      const auto& I = J.at("identity");
      auto id = read_deltas(dir / I.at("file").get<std::string>(), I.at("count").get<int>(), total, keep,
                            I.at("scale_cm_per_unit").get<double>() * kCmToMm);
      if (!id) return id;
      ict.identity = std::move(*id);
    }
    return ict;
  } catch (const nlohmann::json::exception& e) { return fail(json_path.string() + ": " + e.what()); }
}

}  // namespace facesculpt
