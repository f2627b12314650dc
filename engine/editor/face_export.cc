#include "editor/face_export.h"

#include <tiny_gltf.h>

#include <cstring>
#include <fstream>
#include <sstream>

#include "atomic_output.h"

namespace facesculpt {
namespace {

struct Part {
  std::string name;
  const std::vector<Vec3>* V;
  std::vector<Triangle> T;
};

std::vector<Part> parts_of(const ExportedHead& h) {
  std::vector<Part> p;
  p.push_back({"face", &h.face, triangulate(h.faces)});
  if (h.skull) p.push_back({"skull", &h.bones.skull, h.skull->triangles});
  if (h.jaw) p.push_back({"jaw", &h.bones.jaw, h.jaw->triangles});
  return p;
}

std::vector<Vec3> normals_of(const Part& p) {
  std::vector<std::vector<int>> F;
  F.reserve(p.T.size());
  for (const Triangle& t : p.T) F.push_back({t.a, t.b, t.c});
  return vertex_normals(*p.V, F);
}

std::string obj_text(const Part& p, const std::vector<std::vector<int>>* polygons) {
  std::ostringstream o;
  o.precision(9);
  o << "# facesculpt " << p.name << " (millimetres)\n";
  for (const Vec3& v : *p.V) o << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const Vec3& n : normals_of(p)) o << "vn " << n.x() << ' ' << n.y() << ' ' << n.z() << '\n';
  auto face = [&](const std::vector<int>& f) {
    o << 'f';
    for (int i : f) o << ' ' << i + 1 << "//" << i + 1;
    o << '\n';
  };
  if (polygons)
    for (const auto& f : *polygons) face(f);
  else
    for (const Triangle& t : p.T) face({t.a, t.b, t.c});
  return o.str();
}

Status export_obj(const std::filesystem::path& path, const ExportedHead& h) {
  const auto parts = parts_of(h);
  for (const Part& p : parts) {
    std::filesystem::path out = path;
    if (p.name != "face") out.replace_filename(path.stem().string() + "_" + p.name + ".obj");
    if (auto st = write_file_atomic(out, obj_text(p, p.name == "face" ? &h.faces : nullptr)); !st) return st;
  }
  return Ok{};
}

// Appends `bytes` to the buffer, 4-byte aligned, and a view of them.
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

int add_vec3_accessor(tinygltf::Model* m, const std::vector<Vec3>& V, bool bounds) {
  std::vector<float> f;
  f.reserve(V.size() * 3);
  Eigen::Vector3d lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (const Vec3& v : V) {
    for (int c = 0; c < 3; ++c) f.push_back(float(v[c]));
    lo = lo.cwiseMin(v.cast<float>().cast<double>());
    hi = hi.cwiseMax(v.cast<float>().cast<double>());
  }
  tinygltf::Accessor a;
  a.bufferView = add_view(m, f.data(), f.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER);
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.count = V.size();
  a.type = TINYGLTF_TYPE_VEC3;
  if (bounds) {
    a.minValues = {lo.x(), lo.y(), lo.z()};
    a.maxValues = {hi.x(), hi.y(), hi.z()};
  }
  m->accessors.push_back(a);
  return static_cast<int>(m->accessors.size()) - 1;
}

Status export_gltf(const std::filesystem::path& path, const ExportedHead& h, bool binary) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "facesculpt";
  tinygltf::Value::Object extras;
  extras["units"] = tinygltf::Value(std::string("millimetres"));
  extras["frame"] = tinygltf::Value(std::string("head frame: +x the subject's left, +y up, +z forward"));
  m.asset.extras = tinygltf::Value(extras);
  m.buffers.resize(1);
  tinygltf::Scene scene;
  for (const Part& p : parts_of(h)) {
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.attributes["POSITION"] = add_vec3_accessor(&m, *p.V, true);
    prim.attributes["NORMAL"] = add_vec3_accessor(&m, normals_of(p), false);
    std::vector<uint32_t> idx;
    for (const Triangle& t : p.T) idx.insert(idx.end(), {uint32_t(t.a), uint32_t(t.b), uint32_t(t.c)});
    tinygltf::Accessor ia;
    ia.bufferView = add_view(&m, idx.data(), idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    ia.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    ia.count = idx.size();
    ia.type = TINYGLTF_TYPE_SCALAR;
    m.accessors.push_back(ia);
    prim.indices = static_cast<int>(m.accessors.size()) - 1;
    tinygltf::Mesh mesh;
    mesh.name = p.name;
    mesh.primitives.push_back(prim);
    m.meshes.push_back(mesh);
    tinygltf::Node node;
    node.name = p.name;
    node.mesh = static_cast<int>(m.meshes.size()) - 1;
    m.nodes.push_back(node);
    scene.nodes.push_back(static_cast<int>(m.nodes.size()) - 1);
  }
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&m, out, !binary, binary))
    return fail("export: could not encode " + path.string());
  return write_file_atomic(path, out.str());
}

}  // namespace

ExportedHead exported_head(const Editor& editor) {
  const Model& m = editor.model();
  return {editor.face(), m.faces, editor.bones(), &m.skull, &m.jaw};
}

Status export_head(const std::filesystem::path& path, const ExportedHead& head) {
  const std::string ext = path.extension().string();
  if (ext == ".obj") return export_obj(path, head);
  if (ext == ".gltf") return export_gltf(path, head, false);
  if (ext == ".glb") return export_gltf(path, head, true);
  return fail("export: " + path.string() + ": unknown format (use .gltf, .glb or .obj)");
}

}  // namespace facesculpt
