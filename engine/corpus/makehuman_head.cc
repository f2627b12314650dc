#include "corpus/makehuman_head.h"

#include <cmath>
#include <fstream>

#include "bvh.h"
#include "obj_io.h"
#include "target_io.h"

namespace facesculpt {
namespace {

constexpr double kDecimetreToMm = 100.0;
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
      return fail(list_path.string() + ":" + std::to_string(lineno) + ": bad vertex index '" +
                  line + "'");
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
  // Only large hidden regions are cavities (the eye sockets behind the lids, the mouth); small pockets (eye corners, nostril and ear folds)
  // are skin and stay.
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
  return head;
}

Result<MorphTarget> load_crop_target(const std::filesystem::path& data_dir, const std::string& name,
                                     const MakeHumanHead& head) {
  auto dir = data_dir / "makehuman/targets";
  auto path = dir / (name + ".target");
  if (!std::filesystem::exists(path)) path = dir / (name + ".target.gz");
  if (!std::filesystem::exists(path))
    return fail((dir / (name + ".target")).string() + ": target file missing");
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
