#include "editor/face_export.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <tuple>

#include "atomic_output.h"
#include "editor/session.h"
#include "model/deformation_transfer.h"
#include "model/subdivision.h"
#include "solver/gauss_newton.h"

namespace facesculpt {
namespace {

// A mesh of the export: its vertices, triangles, texture coordinates and skin weights.
struct Part {
  std::string name;
  std::string material;  // a key of material_of
  const std::vector<Vec3>* V;
  std::vector<Triangle> T;
  const std::vector<Vec2>* uv = nullptr;                    // #V, or null
  const std::vector<double>* jaw_weight = nullptr;          // #V on the jaw (the rest on `joint`), or null
  Joint joint = Joint::kHead;                               // the whole part's joint when jaw_weight is null
  const std::vector<std::vector<int>>* polygons = nullptr;  // the OBJ's faces (null: T)
  // The character's parts name their joints by bone index: per vertex (`skin`) or the whole part's
  // (`bone`, when >= 0); both unset: the head's joints above.
  const CharacterSkin* skin = nullptr;
  int bone = -1;
};

std::vector<Part> parts_of(const ExportedHead& h) {
  std::vector<Part> p;
  Part face{"face", "skin", &h.face, triangulate(h.faces), nullptr, nullptr, Joint::kHead, nullptr};
  face.uv = h.uv.size() == h.face.size() ? &h.uv : nullptr;
  face.jaw_weight = h.jaw_weight.size() == h.face.size() ? &h.jaw_weight : nullptr;
  face.polygons = &h.faces;
  p.push_back(std::move(face));
  if (h.skull)
    p.push_back({"skull", "bone", &h.bones.skull, h.skull->triangles, nullptr, nullptr, Joint::kHead, nullptr});
  if (h.jaw) p.push_back({"jaw", "bone", &h.bones.jaw, h.jaw->triangles, nullptr, nullptr, Joint::kJaw, nullptr});
  for (const PlacedHelper& x : h.helpers) {
    Part q{x.name,       x.name.rfind("eye", 0) == 0 ? "eye" : x.name == "tongue" ? "tongue" : "teeth",
           &x.V,         triangulate(x.F),
           nullptr,      nullptr,
           Joint::kHead, nullptr};
    q.uv = x.uv.size() == x.V.size() ? &x.uv : nullptr;
    q.joint = x.joint;
    q.polygons = &x.F;
    p.push_back(std::move(q));
  }
  return p;
}

std::vector<Vec3> normals_of(const Part& p) {
  std::vector<std::vector<int>> F;
  F.reserve(p.T.size());
  for (const Triangle& t : p.T) F.push_back({t.a, t.b, t.c});
  return vertex_normals(*p.V, F);
}

// OBJ texture coordinates are bottom-up (v = 0 at the bottom), as base.obj's and the model's.
std::string obj_text(const Part& p) {
  std::ostringstream o;
  o.precision(9);
  o << "# facesculpt " << p.name << " (millimetres)\n";
  for (const Vec3& v : *p.V) o << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  if (p.uv)
    for (const Vec2& t : *p.uv) o << "vt " << t.x() << ' ' << t.y() << '\n';
  for (const Vec3& n : normals_of(p)) o << "vn " << n.x() << ' ' << n.y() << ' ' << n.z() << '\n';
  auto face = [&](const std::vector<int>& f) {
    o << 'f';
    for (int i : f) {
      o << ' ' << i + 1 << '/';
      if (p.uv) o << i + 1;
      o << '/' << i + 1;
    }
    o << '\n';
  };
  if (p.polygons)
    for (const auto& f : *p.polygons) face(f);
  else
    for (const Triangle& t : p.T) face({t.a, t.b, t.c});
  return o.str();
}

Status export_obj(const std::filesystem::path& path, const ExportedHead& h) {
  for (const Part& p : parts_of(h)) {
    std::filesystem::path out = path;
    if (p.name != "face") out.replace_filename(path.stem().string() + "_" + p.name + ".obj");
    if (auto st = write_file_atomic(out, obj_text(p)); !st) return st;
  }
  return Ok{};
}

// ---- glTF ----

// Appends `bytes` to the buffer, 4-byte aligned, and a view of them (target 0: none, as for
// sparse indices and inverse bind matrices).
int add_view(tinygltf::Model* m, const void* data, size_t bytes, int target) {
  auto& buf = m->buffers[0].data;
  while (buf.size() % 4) buf.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buf.size();
  view.byteLength = bytes;
  view.target = target;
  const auto* b = static_cast<const unsigned char*>(data);
  buf.insert(buf.end(), b, b + bytes);
  m->bufferViews.push_back(view);
  return static_cast<int>(m->bufferViews.size()) - 1;
}

int push_accessor(tinygltf::Model* m, tinygltf::Accessor a) {
  m->accessors.push_back(std::move(a));
  return static_cast<int>(m->accessors.size()) - 1;
}

// An accessor over a new view of `bytes` of `data`: `count` elements of `type` (VEC3, ...) with
// components of `component` (FLOAT, ...), not yet pushed (a caller may add bounds).
tinygltf::Accessor view_accessor(tinygltf::Model* m, const void* data, size_t bytes, int target, int component,
                                 size_t count, int type) {
  tinygltf::Accessor a;
  a.bufferView = add_view(m, data, bytes, target);
  a.componentType = component;
  a.count = count;
  a.type = type;
  return a;
}

// The float32 bounds of V (#N by 3), as a reader recomputes them from the stored floats.
void float_bounds(const std::vector<Vec3>& V, std::vector<double>* lo, std::vector<double>* hi) {
  Vec3 a = Vec3::Constant(1e300), b = Vec3::Constant(-1e300);
  for (const Vec3& v : V) {
    a = a.cwiseMin(v.cast<float>().cast<double>());
    b = b.cwiseMax(v.cast<float>().cast<double>());
  }
  *lo = {a.x(), a.y(), a.z()};
  *hi = {b.x(), b.y(), b.z()};
}

int add_vec3_accessor(tinygltf::Model* m, const std::vector<Vec3>& V, bool bounds) {
  std::vector<float> f;
  f.reserve(V.size() * 3);
  for (const Vec3& v : V)
    for (int c = 0; c < 3; ++c) f.push_back(float(v[c]));
  tinygltf::Accessor a = view_accessor(m, f.data(), f.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER,
                                       TINYGLTF_COMPONENT_TYPE_FLOAT, V.size(), TINYGLTF_TYPE_VEC3);
  if (bounds) float_bounds(V, &a.minValues, &a.maxValues);
  return push_accessor(m, std::move(a));
}

// glTF's texture origin is the top left, the model's (OBJ's) the bottom left: v flips.
int add_uv_accessor(tinygltf::Model* m, const std::vector<Vec2>& uv) {
  std::vector<float> f;
  f.reserve(uv.size() * 2);
  for (const Vec2& t : uv) f.insert(f.end(), {float(t.x()), float(1.0 - t.y())});
  return push_accessor(m, view_accessor(m, f.data(), f.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER,
                                        TINYGLTF_COMPONENT_TYPE_FLOAT, uv.size(), TINYGLTF_TYPE_VEC2));
}

// JOINTS_0 and WEIGHTS_0 of a part: a face vertex on the jaw and head by its jaw weight, any
// other part whole on its joint. Unused slots carry joint 0 with weight 0, as the validator
// asks; weights are normalized in float.
std::pair<int, int> add_skin_attributes(tinygltf::Model* m, const Part& p) {
  const size_t n = p.V->size();
  std::vector<uint8_t> joints(4 * n, 0);
  std::vector<float> weights(4 * n, 0.f);
  for (size_t i = 0; i < n && (p.skin || p.bone >= 0); ++i)
    for (int k = 0; k < 4; ++k) {
      joints[4 * i + k] = uint8_t(p.skin ? p.skin->joint[i][k] : k == 0 ? p.bone : 0);
      weights[4 * i + k] = p.skin ? p.skin->weight[i][k] : k == 0 ? 1.f : 0.f;
    }
  for (size_t i = 0; i < n && !p.skin && p.bone < 0; ++i) {
    const float jaw = p.jaw_weight ? float(std::clamp((*p.jaw_weight)[i], 0.0, 1.0)) : 0.f;
    if (!p.jaw_weight || jaw == 0.f) {
      joints[4 * i] = uint8_t(p.joint);
      weights[4 * i] = 1.f;
    } else if (jaw == 1.f) {
      joints[4 * i] = uint8_t(Joint::kJaw);
      weights[4 * i] = 1.f;
    } else {
      joints[4 * i] = uint8_t(Joint::kJaw);
      weights[4 * i] = jaw;
      joints[4 * i + 1] = uint8_t(Joint::kHead);
      weights[4 * i + 1] = 1.f - jaw;
    }
  }
  tinygltf::Accessor ja = view_accessor(m, joints.data(), joints.size(), TINYGLTF_TARGET_ARRAY_BUFFER,
                                        TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, n, TINYGLTF_TYPE_VEC4);
  tinygltf::Accessor wa = view_accessor(m, weights.data(), weights.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER,
                                        TINYGLTF_COMPONENT_TYPE_FLOAT, n, TINYGLTF_TYPE_VEC4);
  const int j = push_accessor(m, std::move(ja));
  return {j, push_accessor(m, std::move(wa))};
}

// A target moving at most this fraction of the vertices is stored sparse (indices + values of
// the moved ones only); a global slider moves them all and stays dense.
constexpr double kSparseFraction = 1.0 / 3.0;
constexpr float kUnmoved = 1e-6f;  // mm: below it a vertex counts as unmoved (float noise)

// A view of `count` zero vec3s, one per count in the asset, that sparse targets stand on. glTF
// lets a sparse accessor go without one (zeros by definition), but Godot 3.2's importer then
// never finishes (measured: a 13,380-vertex character with 53 such targets did not import in
// 500 s; with this view it does in 11 s, the GLB 167 KB larger).
int zero_view(tinygltf::Model* m, size_t count) {
  const std::string name = "zeros_" + std::to_string(count);
  for (size_t k = 0; k < m->bufferViews.size(); ++k)
    if (m->bufferViews[k].name == name) return static_cast<int>(k);
  const std::vector<float> zeros(3 * count, 0.f);
  const int view = add_view(m, zeros.data(), zeros.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER);
  m->bufferViews[view].name = name;
  m->bufferViews[view].byteStride = 12;
  return view;
}

// A morph target's POSITION displacements: sparse when few vertices move, with the bounds of
// every element (unmoved ones are zero) as the specification asks of POSITION accessors.
int add_target_accessor(tinygltf::Model* m, const std::vector<Vec3>& delta) {
  std::vector<uint32_t> moved;
  for (size_t i = 0; i < delta.size(); ++i)
    if (delta[i].cast<float>().cwiseAbs().maxCoeff() > kUnmoved) moved.push_back(uint32_t(i));
  if (moved.size() > kSparseFraction * delta.size()) return add_vec3_accessor(m, delta, true);
  std::vector<Vec3> stored;  // what a reader reconstructs: zero, then the moved values
  for (uint32_t i : moved) stored.push_back(delta[i]);
  tinygltf::Accessor a;
  a.bufferView = zero_view(m, delta.size());
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.count = delta.size();
  a.type = TINYGLTF_TYPE_VEC3;
  if (moved.size() < delta.size()) stored.push_back(Vec3::Zero());
  float_bounds(stored, &a.minValues, &a.maxValues);
  if (moved.size() < delta.size()) stored.pop_back();
  if (!moved.empty()) {  // none moved: the zeros alone
    std::vector<float> f;
    for (const Vec3& v : stored)
      for (int c = 0; c < 3; ++c) f.push_back(float(v[c]));
    a.sparse.isSparse = true;
    a.sparse.count = static_cast<int>(moved.size());
    a.sparse.indices.bufferView = add_view(m, moved.data(), moved.size() * 4, 0);
    a.sparse.indices.byteOffset = 0;
    a.sparse.indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    a.sparse.values.bufferView = add_view(m, f.data(), f.size() * 4, 0);
    a.sparse.values.byteOffset = 0;
  }
  return push_accessor(m, std::move(a));
}

int add_indices(tinygltf::Model* m, const std::vector<Triangle>& T) {
  std::vector<uint32_t> idx;
  for (const Triangle& t : T) idx.insert(idx.end(), {uint32_t(t.a), uint32_t(t.b), uint32_t(t.c)});
  return push_accessor(m, view_accessor(m, idx.data(), idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER,
                                        TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, idx.size(), TINYGLTF_TYPE_SCALAR));
}

// Metallic-roughness materials, untextured (the texture coordinates are MakeHuman's layout, for
// a texture the engine brings): a neutral skin tone, bone, eye white, enamel and tongue.
struct MaterialSpec {
  const char* name;
  double r, g, b, roughness;
};
constexpr MaterialSpec kMaterials[] = {{"skin", 0.80, 0.60, 0.49, 0.5},
                                       {"bone", 0.89, 0.85, 0.79, 0.7},
                                       {"eye", 0.93, 0.93, 0.91, 0.1},
                                       {"teeth", 0.95, 0.93, 0.86, 0.3},
                                       {"tongue", 0.75, 0.36, 0.38, 0.4}};

int material_of(tinygltf::Model* m, const std::string& name) {
  for (size_t i = 0; i < m->materials.size(); ++i)
    if (m->materials[i].name == name) return static_cast<int>(i);
  for (const MaterialSpec& s : kMaterials)
    if (name == s.name) {
      tinygltf::Material mat;
      mat.name = s.name;
      mat.pbrMetallicRoughness.baseColorFactor = {s.r, s.g, s.b, 1.0};
      mat.pbrMetallicRoughness.metallicFactor = 0.0;
      mat.pbrMetallicRoughness.roughnessFactor = s.roughness;
      m->materials.push_back(mat);
      return static_cast<int>(m->materials.size()) - 1;
    }
  return -1;
}

// The face's morph targets on its primitive, their names in mesh.extras.targetNames (the
// convention engines read) and their units beside them.
void add_morphs(tinygltf::Model* m, const std::vector<FaceMorph>& morphs, tinygltf::Primitive* prim,
                tinygltf::Mesh* mesh) {
  tinygltf::Value::Array names, units;
  for (const FaceMorph& f : morphs) {
    prim->targets.push_back({{"POSITION", add_target_accessor(m, f.delta)}});
    names.push_back(tinygltf::Value(f.name));
    units.push_back(tinygltf::Value(f.unit));
    mesh->weights.push_back(0.0);
  }
  tinygltf::Value::Object extras;
  extras["targetNames"] = tinygltf::Value(names);
  extras["targetUnits"] = tinygltf::Value(units);
  mesh->extras = tinygltf::Value(extras);
}

// A skin over the nodes first .. first + #heads - 1, each joint's inverse bind matrix undoing its
// head (every joint's frame has the head frame's axes).
void add_skin(tinygltf::Model* m, const std::string& name, int first, const std::vector<Vec3>& heads, int skeleton) {
  std::vector<float> ibm;
  for (const Vec3& h : heads) {
    Eigen::Matrix4f inv = Eigen::Matrix4f::Identity();
    inv.block<3, 1>(0, 3) = -h.cast<float>();
    ibm.insert(ibm.end(), inv.data(), inv.data() + 16);  // column-major, as glTF stores them
  }
  tinygltf::Accessor a;
  a.bufferView = add_view(m, ibm.data(), ibm.size() * 4, 0);
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.count = heads.size();
  a.type = TINYGLTF_TYPE_MAT4;
  tinygltf::Skin skin;
  skin.name = name;
  for (size_t k = 0; k < heads.size(); ++k) skin.joints.push_back(first + int(k));
  skin.skeleton = skeleton;
  skin.inverseBindMatrices = push_accessor(m, std::move(a));
  m->skins.push_back(skin);
}

// The joint nodes: head at the origin (the root), jaw and eyes its children at their bind
// positions; the inverse bind matrices undo those positions.
int add_skeleton(tinygltf::Model* m, const ExportedHead& h) {
  const int first = static_cast<int>(m->nodes.size());
  for (int j = 0; j < kJointCount; ++j) {
    tinygltf::Node n;
    n.name = kJointNames[j];
    const Vec3 local = j == 0 ? h.joint_position[0] : Vec3(h.joint_position[j] - h.joint_position[0]);
    if (local.squaredNorm() > 0) n.translation = {local.x(), local.y(), local.z()};
    if (j == 0)
      for (int c = 1; c < kJointCount; ++c) n.children.push_back(first + c);
    m->nodes.push_back(n);
  }
  add_skin(m, "head", first, std::vector<Vec3>(h.joint_position, h.joint_position + kJointCount), first);
  return first;
}

// tinygltf keeps extras in its own value type. Numbers stay doubles or integers as they were,
// so the character code reads back to the same ops.
tinygltf::Value gltf_value(const nlohmann::json& j) {
  if (j.is_object()) {
    tinygltf::Value::Object o;
    for (auto it = j.begin(); it != j.end(); ++it) o[it.key()] = gltf_value(it.value());
    return tinygltf::Value(std::move(o));
  }
  if (j.is_array()) {
    tinygltf::Value::Array a;
    for (const auto& x : j) a.push_back(gltf_value(x));
    return tinygltf::Value(std::move(a));
  }
  if (j.is_boolean()) return tinygltf::Value(j.get<bool>());
  if (j.is_number_integer() && j.get<int64_t>() >= INT32_MIN && j.get<int64_t>() <= INT32_MAX)
    return tinygltf::Value(j.get<int>());
  if (j.is_number()) return tinygltf::Value(j.get<double>());
  if (j.is_string()) return tinygltf::Value(j.get<std::string>());
  return tinygltf::Value();
}

// One part as a mesh and a node (skinned when the head is); returns the node's index.
int add_part(tinygltf::Model* m, const Part& p, bool skinned, const std::vector<FaceMorph>& morphs) {
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] = add_vec3_accessor(m, *p.V, true);
  prim.attributes["NORMAL"] = add_vec3_accessor(m, normals_of(p), false);
  if (p.uv) prim.attributes["TEXCOORD_0"] = add_uv_accessor(m, *p.uv);
  if (skinned) std::tie(prim.attributes["JOINTS_0"], prim.attributes["WEIGHTS_0"]) = add_skin_attributes(m, p);
  prim.indices = add_indices(m, p.T);
  prim.material = material_of(m, p.material);
  tinygltf::Mesh mesh;
  mesh.name = p.name;
  if (!morphs.empty()) add_morphs(m, morphs, &prim, &mesh);
  mesh.primitives.push_back(prim);
  m->meshes.push_back(mesh);
  tinygltf::Node node;  // at the root without a transform: a skinned mesh's node must be
  node.name = p.name;
  node.mesh = static_cast<int>(m->meshes.size()) - 1;
  if (skinned) node.skin = 0;
  m->nodes.push_back(node);
  return static_cast<int>(m->nodes.size()) - 1;
}

// The face's coarser levels of detail: level l is the face's first vertices under the polygons
// l Catmull-Clark levels down, with their texture coordinates, skin weights and morph targets
// (the same vertices' values, so a slider moves every level alike).
struct FaceLod {
  std::vector<std::vector<int>> F;
  std::vector<Vec3> V;
  std::vector<Vec2> uv;
  std::vector<double> jaw_weight;
  std::vector<FaceMorph> morphs;
};

// The face's polygons 1 .. lods - 1 Catmull-Clark levels down, each over its first n vertices.
struct FaceLevel {
  std::vector<std::vector<int>> F;
  int n = 0;
};
Result<std::vector<FaceLevel>> face_levels(const std::vector<std::vector<int>>& faces, int lods) {
  std::vector<FaceLevel> out;
  const std::vector<std::vector<int>>* F = &faces;
  for (int l = 1; l < lods; ++l) {
    auto coarse = coarser_faces(*F);
    if (!coarse) return fail(coarse.error() + " (level " + std::to_string(l) + ")");
    FaceLevel level{std::move(*coarse), 0};
    for (const auto& f : level.F)
      for (int v : f) level.n = std::max(level.n, v + 1);
    out.push_back(std::move(level));
    F = &out.back().F;
  }
  return out;
}

Result<std::vector<FaceLod>> face_lods(const ExportedHead& h) {
  auto levels = face_levels(h.faces, h.lods);
  if (!levels) return levels;
  std::vector<FaceLod> out;
  for (FaceLevel& level : *levels) {
    FaceLod lod;
    lod.F = std::move(level.F);
    const int n = level.n;
    auto first = [n](const auto& all) {
      return std::decay_t<decltype(all)>(all.begin(), all.begin() + std::min<size_t>(n, all.size()));
    };
    lod.V = first(h.face);
    if (h.uv.size() == h.face.size()) lod.uv = first(h.uv);
    if (h.jaw_weight.size() == h.face.size()) lod.jaw_weight = first(h.jaw_weight);
    for (const FaceMorph& f : h.morphs) lod.morphs.push_back({f.name, f.unit, first(f.delta)});
    out.push_back(std::move(lod));
  }
  return out;
}

// An asset with its units, frame and character code, and one empty buffer.
tinygltf::Model empty_asset(const ExportedHead& h) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "facesculpt";
  tinygltf::Value::Object extras;
  extras["units"] = tinygltf::Value(std::string("millimetres"));
  extras["frame"] = tinygltf::Value(std::string("head frame: +x the subject's left, +y up, +z forward"));
  if (!h.character.is_null()) extras["facesculpt"] = gltf_value(h.character);
  m.asset.extras = tinygltf::Value(extras);
  m.buffers.resize(1);
  return m;
}

// Encodes `m` (.glb when `binary`) and writes it whole or not at all.
Status write_asset(const std::filesystem::path& path, tinygltf::Model* m, bool binary) {
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(m, out, !binary, binary)) return fail("export: could not encode " + path.string());
  return write_file_atomic(path, out.str());
}

// ---- the character's glTF ----

// The skeleton's nodes, each at its head relative to its parent's (no rotation: every bone's
// frame is the head frame's axes, docs/design.md#character-skeleton), and the skin over them.
// Returns the root nodes.
std::vector<int> add_character_skeleton(tinygltf::Model* m, const ExportedBody& b) {
  const int first = static_cast<int>(m->nodes.size());
  const int n = static_cast<int>(b.bone_names.size());
  std::vector<int> roots;
  for (int k = 0; k < n; ++k) {
    tinygltf::Node node;
    node.name = b.bone_names[k];
    const int parent = b.bone_parent[k];
    const Vec3 local = parent < 0 ? b.bone_head[k] : Vec3(b.bone_head[k] - b.bone_head[parent]);
    if (local.squaredNorm() > 0) node.translation = {local.x(), local.y(), local.z()};
    m->nodes.push_back(node);
    if (parent < 0) roots.push_back(first + k);
    else m->nodes[first + parent].children.push_back(first + k);
  }
  add_skin(m, "character", first, b.bone_head, roots.size() == 1 ? roots[0] : -1);
  return roots;
}

// The skin material in the labels' colour and the eyes' material with the iris texture (its PNG
// in the buffer), made before the parts so that material_of finds them.
void add_character_materials(tinygltf::Model* m, const ExportedBody& b) {
  tinygltf::Material skin;
  skin.name = "skin";
  skin.pbrMetallicRoughness.baseColorFactor = {b.skin_colour.x(), b.skin_colour.y(), b.skin_colour.z(), 1.0};
  skin.pbrMetallicRoughness.metallicFactor = 0.0;
  skin.pbrMetallicRoughness.roughnessFactor = 0.5;
  m->materials.push_back(skin);
  tinygltf::Image image;
  image.name = "iris";
  image.mimeType = "image/png";
  image.bufferView = add_view(m, b.eye_png.data(), b.eye_png.size(), 0);
  m->images.push_back(image);
  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
  m->samplers.push_back(sampler);
  tinygltf::Texture texture;
  texture.source = 0;
  texture.sampler = 0;
  m->textures.push_back(texture);
  tinygltf::Material eye;
  eye.name = "eye";
  eye.pbrMetallicRoughness.baseColorTexture.index = 0;
  eye.pbrMetallicRoughness.metallicFactor = 0.0;
  eye.pbrMetallicRoughness.roughnessFactor = 0.1;
  m->materials.push_back(eye);
}

// A coarser level's values from the finest's: the face's first vertices, the same body
// vertices, its own seam centres (means, so that positions and displacements alike follow).
template <class T>
std::vector<T> level_values(const CharacterTopology& fine, const CharacterTopology& level, const std::vector<T>& x) {
  std::vector<T> out(x.begin(), x.begin() + level.face_vertices);
  out.insert(out.end(), x.begin() + fine.face_vertices, x.begin() + fine.face_vertices + fine.body_vertex.size());
  append_centres(level, &out);
  return out;
}

// Joint influences of a coarser level: its vertices' from the finest (centres: the strongest of
// their polygon's first vertex, which sits on the seam's body side).
CharacterSkin level_skin(const CharacterTopology& fine, const CharacterTopology& level, const CharacterSkin& s) {
  CharacterSkin out;
  auto take = [&](int v) {
    out.joint.push_back(s.joint[v]);
    out.weight.push_back(s.weight[v]);
  };
  for (int v = 0; v < level.face_vertices; ++v) take(v);
  for (size_t k = 0; k < fine.body_vertex.size(); ++k) take(fine.face_vertices + static_cast<int>(k));
  for (const auto& p : level.centre_of) {
    out.joint.push_back(out.joint[p[0]]);
    out.weight.push_back(out.weight[p[0]]);
  }
  return out;
}

Status export_character_gltf(const std::filesystem::path& path, const ExportedHead& h, bool binary) {
  const ExportedBody& b = h.body;
  tinygltf::Model m = empty_asset(h);
  add_character_materials(&m, b);
  tinygltf::Scene scene;
  Part body{"body", "skin", &b.V, triangulate(b.topology.F), &b.uv, nullptr, Joint::kHead, &b.topology.F, &b.skin, -1};
  scene.nodes.push_back(add_part(&m, body, true, b.morphs));
  // Coarser levels of the face part: nodes outside the scene that the body's node lists in
  // MSFT_lod's order, finest first.
  std::vector<std::vector<Vec3>> lod_V;
  std::vector<std::vector<Vec2>> lod_uv;
  std::vector<CharacterSkin> lod_skin;
  tinygltf::Value::Array ids;
  for (const CharacterTopology& level : b.lods) {
    lod_V.push_back(level_values(b.topology, level, b.V));
    lod_uv.push_back(level_values(b.topology, level, b.uv));
    lod_skin.push_back(level_skin(b.topology, level, b.skin));
  }
  for (size_t l = 0; l < b.lods.size(); ++l) {
    std::vector<FaceMorph> morphs;
    for (const FaceMorph& f : b.morphs)
      morphs.push_back({f.name, f.unit, level_values(b.topology, b.lods[l], f.delta)});
    Part q{"body_lod" + std::to_string(l + 1),
           "skin",
           &lod_V[l],
           triangulate(b.lods[l].F),
           &lod_uv[l],
           nullptr,
           Joint::kHead,
           nullptr,
           &lod_skin[l],
           -1};
    ids.push_back(tinygltf::Value(add_part(&m, q, true, morphs)));
  }
  if (!ids.empty()) {
    tinygltf::Value::Object lod;
    lod["ids"] = tinygltf::Value(ids);
    m.nodes[scene.nodes.back()].extensions["MSFT_lod"] = tinygltf::Value(lod);
    m.extensionsUsed.push_back("MSFT_lod");
  }
  CharacterSkin eye_skin;
  for (int j : b.eye_joint) {
    eye_skin.joint.push_back({j, 0, 0, 0});
    eye_skin.weight.push_back({1.f, 0.f, 0.f, 0.f});
  }
  Part eyes{"eyes", "eye", &b.eyes, triangulate(b.eye_F), &b.eye_uv, nullptr, Joint::kHead, &b.eye_F, &eye_skin, -1};
  scene.nodes.push_back(add_part(&m, eyes, true, {}));
  const Vec3& jaw_joint = h.joint_position[static_cast<int>(Joint::kJaw)];
  for (const Part& p : parts_of(h)) {
    if (p.name == "face" || p.name.rfind("eye", 0) == 0) continue;  // in the body; the proxy
    if ((p.name == "skull" || p.name == "jaw") && !h.with_bones) continue;
    Part q = p;
    q.bone = p.joint == Joint::kJaw ? b.jaw_bone : b.head_bone;
    std::vector<FaceMorph> jaw_open;
    if (p.joint == Joint::kJaw && !h.jaw_open.isIdentity()) {
      FaceMorph f{"jawOpen", "weight", std::vector<Vec3>(p.V->size())};
      for (size_t v = 0; v < p.V->size(); ++v)
        f.delta[v] = h.jaw_open * ((*p.V)[v] - jaw_joint) + jaw_joint - (*p.V)[v];
      jaw_open.push_back(std::move(f));
    }
    scene.nodes.push_back(add_part(&m, q, true, jaw_open));
  }
  for (int root : add_character_skeleton(&m, b)) scene.nodes.push_back(root);
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  return write_asset(path, &m, binary);
}

Status export_gltf(const std::filesystem::path& path, const ExportedHead& h, bool binary) {
  auto lods = face_lods(h);
  if (!lods) return fail("export: " + path.string() + ": " + lods.error());
  tinygltf::Model m = empty_asset(h);
  tinygltf::Scene scene;
  const bool skinned = h.jaw_weight.size() == h.face.size();
  for (const Part& p : parts_of(h)) {
    const bool face = p.name == "face";
    std::vector<FaceMorph> jaw_open;
    if (!face && p.joint == Joint::kJaw && !h.jaw_open.isIdentity()) {
      const Vec3& c = h.joint_position[static_cast<int>(Joint::kJaw)];
      FaceMorph f{"jawOpen", "weight", std::vector<Vec3>(p.V->size())};
      for (size_t v = 0; v < p.V->size(); ++v) f.delta[v] = h.jaw_open * ((*p.V)[v] - c) + c - (*p.V)[v];
      jaw_open.push_back(std::move(f));
    }
    scene.nodes.push_back(add_part(&m, p, skinned, face ? h.morphs : jaw_open));
    if (!face || lods->empty()) continue;
    // The coarser levels are nodes outside the scene that the face's node lists in MSFT_lod's
    // order, finest first; an engine without the extension shows the face.
    tinygltf::Value::Array ids;
    for (size_t l = 0; l < lods->size(); ++l) {
      const FaceLod& x = (*lods)[l];
      Part q{
          "face_lod" + std::to_string(l + 1), "skin", &x.V, triangulate(x.F), nullptr, nullptr, Joint::kHead, nullptr};
      q.uv = x.uv.empty() ? nullptr : &x.uv;
      q.jaw_weight = x.jaw_weight.empty() ? nullptr : &x.jaw_weight;
      ids.push_back(tinygltf::Value(add_part(&m, q, skinned, x.morphs)));
    }
    tinygltf::Value::Object lod;
    lod["ids"] = tinygltf::Value(ids);
    m.nodes[scene.nodes.back()].extensions["MSFT_lod"] = tinygltf::Value(lod);
    m.extensionsUsed.push_back("MSFT_lod");
  }
  if (skinned) scene.nodes.push_back(add_skeleton(&m, h));
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  return write_asset(path, &m, binary);
}

// ---- placing the parts ----

// Per face vertex, its weight on the jaw: per patch the fraction of its anatomical samples that
// lie over the jaw, blended over the vertex's patches with the model's weights, so that the
// chin and lower lip follow the jaw fully, the cheeks partly and the rest not (#V).
std::vector<double> jaw_weights(const Model& model) {
  std::vector<double> jaw(model.patches.size(), 0), all(model.patches.size(), 0);
  for (const AnatomicalSample& a : model.samples) {
    all[a.patch] += 1;
    jaw[a.patch] += a.bone == 1;
  }
  std::vector<double> w(model.mean_face.size(), 0);
  for (size_t k = 0; k < model.patches.size(); ++k) {
    if (all[k] == 0 || jaw[k] == 0) continue;
    const Patch& p = model.patches[k];
    for (size_t i = 0; i < p.vertices.size(); ++i) w[p.vertices[i]] += p.weight[i] * jaw[k] / all[k];
  }
  return w;
}

// A bone's similarity from its rest (the model's mean) to now. The jaw's opens the mouth,
// carries the lower teeth and tongue and places the jaw joint; the skull's carries the upper
// teeth.
struct BoneMotion {
  Eigen::Affine3d skull, jaw;
};
BoneMotion bone_motion(const Model& model, const BoneState& bones) {
  return {similarity_fit(model.skull.mean, bones.skull), similarity_fit(model.jaw.mean, bones.jaw)};
}

PlacedHelper placed(const HelperMesh& h, const Model& model, const std::vector<Vec3>& face, const BoneMotion& bones) {
  PlacedHelper p{h.name, {}, h.F, h.uv, Joint::kHead};
  if (h.bone == kFollowsJaw) {
    p.V = transformed(bones.jaw, h.V);
    p.joint = Joint::kJaw;
  } else if (h.bone == kFollowsSkull) {
    p.V = transformed(bones.skull, h.V);
  } else {
    p.V = transformed(similarity_fit(gather(model.mean_face, h.anchors), gather(face, h.anchors)), h.V);
    p.joint = h.name == "eye_l" ? Joint::kEyeL : h.name == "eye_r" ? Joint::kEyeR : Joint::kHead;
  }
  return p;
}

Vec3 centroid(const std::vector<Vec3>& V) {
  Vec3 c = Vec3::Zero();
  for (const Vec3& v : V) c += v / static_cast<double>(V.size());
  return c;
}

}  // namespace

ExportedHead exported_head(const Editor& editor) {
  const Model& m = editor.model();
  ExportedHead h;
  h.face = editor.face();
  h.faces = m.faces;
  h.bones = editor.bones();
  h.skull = &m.skull;
  h.jaw = &m.jaw;
  h.uv = m.uv;
  const BoneMotion motion = bone_motion(m, h.bones);
  for (const HelperMesh& x : m.helpers) h.helpers.push_back(placed(x, m, h.face, motion));
  h.jaw_weight = jaw_weights(m);
  // The eyes turn about their centres; without an eye helper its joint sits at the head's origin.
  h.joint_position[int(Joint::kJaw)] = motion.jaw * m.jaw.pivot;
  for (const PlacedHelper& x : h.helpers)
    if (x.joint == Joint::kEyeL || x.joint == Joint::kEyeR) h.joint_position[int(x.joint)] = centroid(x.V);
  return h;
}

Result<std::vector<FaceMorph>> slider_morphs(const Editor& editor) {
  if (editor.in_gesture()) return fail("morph targets: a gesture is under way");
  GaussNewtonSolver solver;
  const Model source = editor.initial_model();
  Editor copy(source, editor.seed(), editor.options());
  copy.set_solver(&solver);
  if (auto st = replay(&copy, editor.log()); !st) return fail("morph targets: replaying the edits: " + st.error());
  const std::vector<Vec3> now = copy.face();
  std::vector<FaceMorph> out;
  for (const SemanticDirection& s : source.semantics) {
    // One unit of the feature further than the slider stands now, globally (the bones follow).
    const EditOp step = ops::Semantic{s.name, editor.slider(s.name) + 1.0, std::nullopt};
    if (auto r = copy.apply(step); !r) return fail("morph targets: " + s.name + ": " + r.error());
    const std::vector<Vec3> moved = copy.face();
    if (auto r = copy.apply(ops::Undo{}); !r) return fail("morph targets: " + s.name + ": " + r.error());
    FaceMorph f{s.name, s.unit, std::vector<Vec3>(now.size())};
    for (size_t v = 0; v < now.size(); ++v) f.delta[v] = moved[v] - now[v];
    out.push_back(std::move(f));
  }
  return out;
}

Result<std::vector<FaceMorph>> expression_morphs(const Model& model, const std::vector<Vec3>& face) {
  auto carried = carry_expressions(model.mean_face, face, model.faces, model.expressions);
  if (!carried) return carried.error_with("expressions: ");
  std::vector<FaceMorph> out;
  for (Expression& e : *carried) out.push_back({e.name, "weight", std::move(e.delta)});
  return out;
}

Eigen::Matrix3d jaw_rotation(const std::vector<Vec3>& face, const std::vector<Vec3>& delta, const Vec3& joint,
                             int chin_vertex, double* miss_mm, double* motion_mm) {
  std::vector<int> chin;
  for (size_t v = 0; v < face.size(); ++v)
    if ((face[v] - face[chin_vertex]).norm() < 20) chin.push_back(static_cast<int>(v));
  // Kabsch about a fixed centre: R = U V^T of sum (q - joint)(p - joint)^T.
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (int v : chin) S += (face[v] + delta[v] - joint) * (face[v] - joint).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) R = svd.matrixU() * Eigen::Vector3d(1, 1, -1).asDiagonal() * svd.matrixV().transpose();
  double miss = 0, motion = 0;
  for (int v : chin) {
    miss += (joint + R * (face[v] - joint) - face[v] - delta[v]).squaredNorm() / chin.size();
    motion += delta[v].squaredNorm() / chin.size();
  }
  if (miss_mm) *miss_mm = std::sqrt(miss);
  if (motion_mm) *motion_mm = std::sqrt(motion);
  return R;
}

Result<ExportedHead> game_asset(const Editor& editor, const Session& session) {
  auto morphs = slider_morphs(editor);
  if (!morphs) return morphs;
  ExportedHead h = exported_head(editor);
  auto expressions = expression_morphs(editor.model(), h.face);
  if (!expressions) return expressions;
  h.morphs = std::move(*morphs);
  const auto chin = editor.model().landmarks.find("pogonion");
  for (FaceMorph& f : *expressions) {
    if (f.name == "jawOpen" && chin != editor.model().landmarks.end() && h.jaw_weight.size() == h.face.size())
      h.jaw_open = jaw_rotation(h.face, f.delta, h.joint_position[static_cast<int>(Joint::kJaw)], chin->second);
    h.morphs.push_back(std::move(f));
  }
  h.character = character_code(session, editor);
  return h;
}

Result<ExportedBody> exported_body(const Editor& editor, const ExportedHead& h, const BodyField* given) {
  const Model& model = editor.model();
  const CharacterRig& rig = model.character;
  if (rig.empty()) return fail("character: the model carries none (built before format 3)");
  if (rig.bones.size() > 255) return fail("character: more than 255 bones");
  ExportedBody b;
  const int nv = static_cast<int>(h.face.size());
  b.topology = character_topology(model, h.faces, nv);
  auto levels = face_levels(h.faces, h.lods);  // coarser levels, as the head's
  if (!levels) return levels.error_with("character: ");
  for (const FaceLevel& level : *levels) b.lods.push_back(character_topology(model, level.F, level.n));
  std::optional<BodyField> made;
  if (!given) made.emplace(rig);
  const BodyField& field = given ? *given : *made;
  const Vec3 jaw = h.joint_position[static_cast<int>(Joint::kJaw)];
  const std::array<Vec3, 2> eyes = {h.joint_position[static_cast<int>(Joint::kEyeL)],
                                    h.joint_position[static_cast<int>(Joint::kEyeR)]};
  const CharacterPose pose =
      character_pose(model, field, b.topology, h.face, character_labels(model, editor), jaw, eyes);
  b.V = pose.V;
  b.bone_head = pose.bone_head;
  b.uv = character_uv(model, b.topology);
  b.skin = character_skin(model, b.topology, h.jaw_weight);
  for (const SkeletonBone& s : rig.bones) {
    b.bone_names.push_back(s.name);
    b.bone_parent.push_back(s.parent);
  }
  b.head_bone = std::max(0, bone_index(rig, "head"));
  b.jaw_bone = std::max(0, bone_index(rig, "jaw"));
  // The morph targets on the body: a slider's the character one unit further (its face from the
  // solver's linearization, its body from the macro targets), an expression's the face alone.
  for (const FaceMorph& f : h.morphs) {
    FaceMorph out{f.name, f.unit, {}};
    const bool slider = std::any_of(model.semantics.begin(), model.semantics.end(),
                                    [&](const SemanticDirection& d) { return d.name == f.name; });
    if (slider) {
      std::vector<Vec3> face = h.face;
      for (int v = 0; v < nv; ++v) face[v] += f.delta[v];
      const CharacterPose moved =
          character_pose(model, field, b.topology, face, character_labels(model, editor, f.name), jaw, eyes);
      for (size_t v = 0; v < b.V.size(); ++v) out.delta.push_back(moved.V[v] - pose.V[v]);
    } else {
      out.delta = f.delta;
      out.delta.resize(nv + b.topology.body_vertex.size(), Vec3::Zero());
      append_centres(b.topology, &out.delta);
    }
    b.morphs.push_back(std::move(out));
  }
  b.eyes = eye_proxy_positions(model, h, &b.eye_joint);
  b.eye_F = rig.eyes.F;
  b.eye_uv = rig.eyes.uv;
  b.eye_png = rig.eyes.texture_png;
  b.skin_colour = skin_colour(character_labels(model, editor));
  return b;
}

Status export_head(const std::filesystem::path& path, const ExportedHead& head) {
  const std::string ext = path.extension().string();
  if (ext == ".obj") return export_obj(path, head);
  const bool character = !head.body.V.empty();
  if (ext == ".gltf") return character ? export_character_gltf(path, head, false) : export_gltf(path, head, false);
  if (ext == ".glb") return character ? export_character_gltf(path, head, true) : export_gltf(path, head, true);
  return fail("export: " + path.string() + ": unknown format (use .gltf, .glb or .obj)");
}

Status export_editor(const std::filesystem::path& path, const Editor& editor, const Session& session,
                     const ExportOptions& options) {
  const int lods = options.lods;
  const std::string ext = path.extension().string();
  const int most = editor.model().subdivisions + 1;
  if (lods < 1 || lods > most)
    return fail("export: " + std::to_string(lods) + " levels of detail: this model has " + std::to_string(most) +
                " (1 + its subdivisions)");
  if (ext != ".gltf" && ext != ".glb") {
    if (lods > 1) return fail("export: " + path.string() + ": levels of detail need .gltf or .glb");
    return export_head(path, exported_head(editor));
  }
  auto head = game_asset(editor, session);
  if (!head) return head.error_with("export: ");
  head->lods = lods;
  if (!options.head_only && !editor.model().character.empty()) {
    auto body = exported_body(editor, *head);
    if (!body) return body.error_with("export: ");
    head->body = std::move(*body);
    head->with_bones = options.with_bones;
  }
  return export_head(path, *head);
}

}  // namespace facesculpt
