#include "corpus/makehuman_head.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "bvh.h"
#include "obj_io.h"
#include "target_io.h"

namespace facesculpt {
namespace {

constexpr double kNeckMarginMm = 20.0;
constexpr int kCavityMinVertices = 20;  // eye sockets have 46, the mouth ~400, pockets <= 5

// Unit directions spread evenly over the sphere (Fibonacci lattice).
std::vector<Vec3> sphere_directions(int n) {
  std::vector<Vec3> d;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    double y = 1 - 2 * (i + 0.5) / n, r = std::sqrt(1 - y * y), phi = golden * i;
    d.emplace_back(r * std::cos(phi), y, r * std::sin(phi));
  }
  return d;
}

// A polygon's corners as (vertex, texture coordinate) indices into base.obj, 0-based.
using Corners = std::vector<std::pair<int, int>>;

struct TexturedGroups {
  std::vector<Vec2> vt;                           // #VT
  std::map<std::string, std::vector<Corners>> F;  // the groups asked for: their polygons
};

// base.obj's `vt` lines and the `v/vt` corners of the faces in `groups` (read_obj keeps
// positions only). A face without texture coordinates is an error: MakeHuman's have them all.
Result<TexturedGroups> read_textured_groups(const std::filesystem::path& path, const std::set<std::string>& groups,
                                            int vertex_count) {
  std::ifstream in(path);
  if (!in) return fail(path.string() + ": cannot open file");
  TexturedGroups out;
  std::string line, group;
  int lineno = 0;
  std::vector<std::pair<int, Corners>> pending;  // line, corners: vt indices checked at the end
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = path.string() + ":" + std::to_string(lineno) + ": ";
    if (line.rfind("vt ", 0) == 0) {
      std::istringstream ss(line.substr(3));
      Vec2 t;
      if (!(ss >> t[0] >> t[1]) || !std::isfinite(t[0]) || !std::isfinite(t[1]))
        return fail(where + "malformed texture coordinate line");
      out.vt.push_back(t);
    } else if (line.rfind("g ", 0) == 0 || line == "g") {
      group = line.size() > 2 ? line.substr(2) : "";
    } else if (line.rfind("f ", 0) == 0 && groups.count(group)) {
      std::istringstream ss(line.substr(2));
      Corners f;
      for (std::string tok; ss >> tok;) {
        long v = 0, t = 0;
        const char* end = tok.data() + tok.size();
        auto [q, ec] = std::from_chars(tok.data(), end, v);
        if (ec != std::errc() || q == end || *q != '/')
          return fail(where + "face corner '" + tok + "' has no texture coordinate");
        auto [q2, ec2] = std::from_chars(q + 1, end, t);
        if (ec2 != std::errc() || (q2 != end && *q2 != '/') || v < 1 || v > vertex_count || t < 1)
          return fail(where + "malformed face corner '" + tok + "'");
        f.push_back({static_cast<int>(v - 1), static_cast<int>(t - 1)});
      }
      if (f.size() < 3) return fail(where + "face with fewer than 3 vertices");
      out.F[group].push_back(f);
      pending.push_back({lineno, std::move(f)});
    }
  }
  for (const auto& [l, f] : pending)
    for (auto [v, t] : f)
      if (t >= static_cast<int>(out.vt.size()))
        return fail(path.string() + ":" + std::to_string(l) + ": texture coordinate index out of range");
  return out;
}

// One texture coordinate per vertex: at a seam a vertex has several, and it takes the one most
// of its faces use (the lowest index among equals), so that each vertex follows the side of
// the seam it mostly belongs to. `vertices` are base.obj indices; #vertices results.
Result<std::vector<Vec2>> vertex_uvs(const std::vector<Corners>& F, const std::vector<Vec2>& vt,
                                     const std::vector<int>& vertices) {
  std::map<int, std::map<int, int>> uses;  // vertex -> vt -> faces using it
  for (const Corners& f : F)
    for (auto [v, t] : f) ++uses[v][t];
  std::vector<Vec2> uv;
  uv.reserve(vertices.size());
  for (int v : vertices) {
    auto it = uses.find(v);
    if (it == uses.end()) return fail("base.obj vertex " + std::to_string(v) + " has no texture coordinate");
    int best = -1, count = 0;
    for (auto [t, n] : it->second)
      if (n > count) best = t, count = n;
    uv.push_back(vt[best]);
  }
  return uv;
}

// A helper group as a mesh of its own: its vertices (ascending base.obj index) in mm.
Result<HelperMesh> helper_mesh(const HelperGroup& g, const std::vector<Corners>& F, const std::vector<Vec3>& base_mm,
                               const std::vector<Vec2>& vt) {
  std::set<int> used;
  for (const Corners& f : F)
    for (auto [v, t] : f) used.insert(v);
  if (used.empty()) return fail(std::string("base.obj: helper group ") + g.group + " has no faces");
  HelperMesh h;
  h.name = g.name;
  h.bone = g.bone;
  std::map<int, int> index;
  std::vector<int> vertices(used.begin(), used.end());
  for (int v : vertices) {
    index[v] = static_cast<int>(h.V.size());
    h.V.push_back(base_mm[v]);
  }
  for (const Corners& f : F) {
    std::vector<int> p;
    for (auto [v, t] : f) p.push_back(index[v]);
    h.F.push_back(std::move(p));
  }
  auto uv = vertex_uvs(F, vt, vertices);
  if (!uv) return fail(uv.error());
  h.uv = std::move(*uv);
  return h;
}

// The crop's texture coordinates and the helpers, from base.obj's `vt` and face corners.
Status add_textures_and_helpers(const std::filesystem::path& base_path, const std::vector<Vec3>& base_mm,
                                MakeHumanHead* head) {
  std::set<std::string> groups = {"body"};
  for (const HelperGroup& g : kHelperGroups) groups.insert(g.group);
  auto tex = read_textured_groups(base_path, groups, static_cast<int>(base_mm.size()));
  if (!tex) return fail(tex.error());
  auto uv = vertex_uvs(tex->F["body"], tex->vt, head->base_index);
  if (!uv) return fail(base_path.string() + ": " + uv.error());
  head->uv = std::move(*uv);
  int body_count = 0;
  for (const auto& f : head->body_F)
    for (int v : f) body_count = std::max(body_count, v + 1);
  std::vector<int> body(body_count);
  for (int v = 0; v < body_count; ++v) body[v] = v;
  auto body_uv = vertex_uvs(tex->F["body"], tex->vt, body);
  if (!body_uv) return fail(base_path.string() + ": " + body_uv.error());
  head->body_uv = std::move(*body_uv);
  for (const HelperGroup& g : kHelperGroups) {
    auto h = helper_mesh(g, tex->F[g.group], base_mm, tex->vt);
    if (!h) return fail(base_path.string() + ": " + h.error());
    head->helpers.push_back(std::move(*h));
  }
  return Ok{};
}

}  // namespace

Result<MakeHumanHead> crop_makehuman_head(const std::filesystem::path& data_dir) {
  const auto base_path = data_dir / "makehuman/3dobjs/base.obj";
  auto base = read_obj(base_path, {.only_group = "body"});
  if (!base) return fail(base.error());
  if (base->F.empty()) return fail(base_path.string() + ": no faces in group 'body'");
  for (Vec3& v : base->V) v *= kDecimetreToMm;

  const auto list_path = data_dir / "makehuman/head_vertices_hm08.txt";
  std::ifstream in(list_path);
  if (!in) return fail(list_path.string() + ": cannot open file");
  std::vector<int> head_list;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    char* end = nullptr;
    long v = std::strtol(line.c_str(), &end, 10);
    if (end == line.c_str() || *end != '\0' || v < 0 || v >= static_cast<long>(base->V.size()))
      return fail(list_path.string() + ":" + std::to_string(lineno) + ": bad vertex index '" + line + "'");
    head_list.push_back(static_cast<int>(v));
  }
  if (head_list.size() < 100) return fail(list_path.string() + ": too few head vertices");

  // The skin-weight set stops at the chin; extend it down by a margin so that the menton and
  // the jaw line have skin under them, then keep everything of the body above that level.
  double y_cut = 1e300;
  for (int v : head_list) y_cut = std::min(y_cut, base->V[v].y());
  y_cut -= kNeckMarginMm;
  std::vector<char> used(base->V.size(), 0);
  for (const auto& f : base->F)
    for (int v : f) used[v] = 1;
  std::vector<int> keep;
  for (size_t v = 0; v < base->V.size(); ++v)
    if (used[v] && base->V[v].y() >= y_cut) keep.push_back(static_cast<int>(v));

  // Drop what cannot be seen from outside: the mouth cavity behind the lips (and any other
  // enclosed pocket). A vertex is visible if some ray into its normal hemisphere escapes the
  // whole body mesh.
  TriangleBvh body(base->V, triangulate(base->F));
  std::vector<Vec3> normals = vertex_normals(base->V, base->F);
  const std::vector<Vec3> dirs = sphere_directions(96);
  std::vector<char> hidden(base->V.size(), 0);
  for (int v : keep) {
    const Vec3& n = normals[v];
    bool seen = false;
    for (const Vec3& d0 : dirs)
      for (const Vec3& d : {d0, Vec3(-d0.x(), d0.y(), d0.z())}) {  // mirrored: symmetric verdicts
        if (seen || d.dot(n) < 0.05) continue;
        seen = body.first_hit(base->V[v] + 0.01 * n, d, 1e-6) < 0;
      }
    hidden[v] = !seen;
  }
  // Only large hidden regions are cavities (the eye sockets behind the lids, the mouth); small pockets (eye corners,
  // nostril and ear folds) are skin and stay.
  std::vector<int> parent(base->V.size());
  for (size_t v = 0; v < parent.size(); ++v) parent[v] = static_cast<int>(v);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& f : base->F)
    for (size_t k = 0; k < f.size(); ++k) {
      int a = f[k], b = f[(k + 1) % f.size()];
      if (hidden[a] && hidden[b]) parent[find(a)] = find(b);
    }
  std::vector<int> region_size(base->V.size(), 0);
  for (int v : keep)
    if (hidden[v]) ++region_size[find(v)];
  std::vector<int> visible;
  int removed = 0;
  for (int v : keep) {
    if (hidden[v] && region_size[find(v)] >= kCavityMinVertices) ++removed;
    else visible.push_back(v);
  }
  std::vector<int> remap;
  Mesh crop = submesh(*base, visible, &remap);
  std::vector<int> base_of(crop.V.size());
  for (size_t v = 0; v < remap.size(); ++v)
    if (remap[v] >= 0) base_of[remap[v]] = static_cast<int>(v);

  std::vector<int> comp = largest_component(crop);
  std::vector<int> remap2;
  MakeHumanHead head;
  head.skin = submesh(crop, comp, &remap2);
  head.base_index.resize(head.skin.V.size());
  for (size_t v = 0; v < remap2.size(); ++v)
    if (remap2[v] >= 0) head.base_index[remap2[v]] = base_of[v];
  head.base_vertex_count = static_cast<int>(base->V.size());
  head.crop_index.assign(base->V.size(), -1);
  for (size_t v = 0; v < head.base_index.size(); ++v) head.crop_index[head.base_index[v]] = static_cast<int>(v);
  head.removed_interior = removed;
  head.base_V = base->V;
  head.body_F = base->F;
  if (auto st = add_textures_and_helpers(base_path, base->V, &head); !st) return st;
  return head;
}

Result<MorphTarget> load_crop_target(const std::filesystem::path& data_dir, const std::string& name,
                                     const MakeHumanHead& head) {
  auto dir = data_dir / "makehuman/targets";
  auto path = dir / (name + ".target");
  if (!std::filesystem::exists(path)) path = dir / (name + ".target.gz");
  if (!std::filesystem::exists(path)) return fail((dir / (name + ".target")).string() + ": target file missing");
  auto t = read_target(path, head.base_vertex_count);
  if (!t) return fail(t.error());
  MorphTarget m;
  m.name = name;
  m.delta.assign(head.skin.V.size(), Vec3::Zero());
  for (const TargetOffset& o : *t) {
    int c = head.crop_index[o.vertex];
    if (c < 0) continue;
    m.delta[c] = o.delta * kDecimetreToMm;
    m.touches_crop = true;
  }
  return m;
}

}  // namespace facesculpt
