#include "model/expression.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "model/mirror.h"

namespace facesculpt {

std::string mirror_name(const std::string& n) {
  auto ends = [&](const std::string& s) {
    return n.size() > s.size() && n.compare(n.size() - s.size(), s.size(), s) == 0;
  };
  if (ends("_L")) return n.substr(0, n.size() - 2) + "_R";
  if (ends("_R")) return n.substr(0, n.size() - 2) + "_L";
  if (ends("Left")) return n.substr(0, n.size() - 4) + "Right";
  if (ends("Right")) return n.substr(0, n.size() - 5) + "Left";
  return "";
}

double symmetrize_pairs(std::vector<Expression>* expressions, const std::vector<int>& mirror, bool singles) {
  double most = 0;
  for (Expression& l : *expressions) {
    const std::string other = mirror_name(l.name);
    if (other.empty() && singles) {
      const std::vector<Vec3> image = mirrored(l.delta, mirror);
      for (size_t v = 0; v < l.delta.size(); ++v) {
        const Vec3 d = 0.5 * (l.delta[v] + image[v]);
        most = std::max(most, (d - l.delta[v]).norm());
        l.delta[v] = d;
      }
    }
    if (other.empty() || l.name > other) continue;  // each pair once
    for (Expression& r : *expressions) {
      if (r.name != other) continue;
      const size_t nv = l.delta.size();
      std::vector<Vec3> L(nv), R(nv);
      for (size_t v = 0; v < nv; ++v) L[v] = 0.5 * (l.delta[v] + reflected(r.delta[mirror[v]]));
      for (size_t v = 0; v < nv; ++v) R[v] = reflected(L[mirror[v]]);
      for (size_t v = 0; v < nv; ++v) most = std::max({most, (L[v] - l.delta[v]).norm(), (R[v] - r.delta[v]).norm()});
      l.delta = std::move(L);
      r.delta = std::move(R);
    }
  }
  return most;
}

std::string expressions_text(const std::vector<Expression>& expressions, const std::string& header) {
  std::string out = "# " + header + "\n";
  char buf[128];
  for (const Expression& e : expressions) {
    out += "e " + e.name + "\n";
    for (size_t v = 0; v < e.delta.size(); ++v) {
      const Vec3& d = e.delta[v];
      if (d.cwiseAbs().maxCoeff() < 1e-3) continue;
      std::snprintf(buf, sizeof buf, "d %zu %.4f %.4f %.4f\n", v, d.x(), d.y(), d.z());
      out += buf;
    }
  }
  return out;
}

Result<std::vector<Expression>> read_expressions(const std::filesystem::path& path, size_t vertex_count) {
  std::ifstream in(path);
  if (!in) return fail(path.string() + ": cannot be opened");
  std::vector<Expression> out;
  std::set<std::string> names;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const std::string where = path.string() + ":" + std::to_string(n) + ": ";
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string tag, rest;
    ss >> tag;
    if (tag == "e") {
      Expression e;
      if (!(ss >> e.name) || (ss >> rest)) return fail(where + "expected \"e NAME\"");
      if (!names.insert(e.name).second) return fail(where + "expression " + e.name + " appears twice");
      e.delta.assign(vertex_count, Vec3::Zero());
      out.push_back(std::move(e));
    } else if (tag == "d") {
      long long v;
      double x, y, z;
      if (!(ss >> v >> x >> y >> z) || (ss >> rest) || !std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
        return fail(where + "expected \"d VERTEX DX DY DZ\" with finite offsets");
      if (out.empty()) return fail(where + "an offset before the first \"e NAME\"");
      if (v < 0 || static_cast<size_t>(v) >= vertex_count)
        return fail(where + "vertex " + std::to_string(v) + " out of range (the face has " +
                    std::to_string(vertex_count) + ")");
      out.back().delta[v] = Vec3(x, y, z);
    } else {
      return fail(where + "expected \"e NAME\" or \"d VERTEX DX DY DZ\"");
    }
  }
  return out;
}

}  // namespace facesculpt
