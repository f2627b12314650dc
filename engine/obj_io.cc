#include "obj_io.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace facesculpt {
namespace {

// Parses one double from [p, end); advances p. Rejects NaN/Inf.
bool parse_double(const char*& p, const char* end, double* out) {
  while (p < end && (*p == ' ' || *p == '\t')) ++p;
  auto [q, ec] = std::from_chars(p, end, *out);
  if (ec != std::errc() || !std::isfinite(*out)) return false;
  p = q;
  return true;
}

}  // namespace

Result<Mesh> read_obj(const std::filesystem::path& path, const ObjReadOptions& options) {
  std::ifstream in(path);
  if (!in) return fail(path.string() + ": cannot open file");
  Mesh m;
  std::string line, group;
  std::vector<std::vector<long>> raw_faces;
  std::vector<int> face_lines;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const char* p = line.c_str();
    const char* end = p + line.size();
    auto where = [&] { return path.string() + ":" + std::to_string(lineno) + ": "; };
    if (line.rfind("v ", 0) == 0) {
      p += 2;
      Vec3 v;
      for (int k = 0; k < 3; ++k)
        if (!parse_double(p, end, &v[k])) return fail(where() + "malformed vertex line");
      m.V.push_back(v);
    } else if (line.rfind("g ", 0) == 0 || line == "g") {
      group = line.size() > 2 ? line.substr(2) : "";
    } else if (line.rfind("f ", 0) == 0) {
      if (!options.only_group.empty() && group != options.only_group) continue;
      std::istringstream ss(line.substr(2));
      std::string tok;
      std::vector<long> f;
      while (ss >> tok) {
        long idx = 0;
        auto [q, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), idx);
        if (ec != std::errc() || idx == 0 || (q != tok.data() + tok.size() && *q != '/'))
          return fail(where() + "malformed face index '" + tok + "'");
        f.push_back(idx);
      }
      if (f.size() < 3) return fail(where() + "face with fewer than 3 vertices");
      raw_faces.push_back(std::move(f));
      face_lines.push_back(lineno);
    }
  }
  if (in.bad()) return fail(path.string() + ": read error");
  // Resolve indices after all vertices are known (OBJ allows faces before later vertices).
  const long n = static_cast<long>(m.V.size());
  m.F.reserve(raw_faces.size());
  for (size_t i = 0; i < raw_faces.size(); ++i) {
    std::vector<int> f;
    for (long idx : raw_faces[i]) {
      long v = idx > 0 ? idx - 1 : n + idx;
      if (v < 0 || v >= n)
        return fail(path.string() + ":" + std::to_string(face_lines[i]) + ": face index " + std::to_string(idx) +
                    " out of range (" + std::to_string(n) + " vertices)");
      f.push_back(static_cast<int>(v));
    }
    m.F.push_back(std::move(f));
  }
  if (m.V.empty()) return fail(path.string() + ": no vertices (not an OBJ file?)");
  return m;
}

std::string obj_text(const Mesh& m, const std::string& header) {
  std::string s;
  s.reserve(m.V.size() * 36 + m.F.size() * 24);
  if (!header.empty()) {
    std::istringstream hs(header);
    std::string l;
    while (std::getline(hs, l)) s += "# " + l + "\n";
  }
  char buf[128];
  for (const Vec3& v : m.V) {
    // +0.0 avoids "-0.0000" vs "0.0000" differences between equal shapes.
    std::snprintf(buf, sizeof buf, "v %.4f %.4f %.4f\n", v.x() + 0.0, v.y() + 0.0, v.z() + 0.0);
    s += buf;
  }
  for (const auto& f : m.F) {
    s += 'f';
    for (int v : f) {
      s += ' ';
      s += std::to_string(v + 1);
    }
    s += '\n';
  }
  return s;
}

}  // namespace facesculpt
