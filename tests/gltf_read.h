// Reading a glTF in the tests as an engine does: an accessor's elements (sparse ones included)
// and meshes by name.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <tiny_gltf.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "mesh.h"

namespace facesculpt {

// A GLB file as tinygltf reads it (a failed read fails the calling test and gives an empty model).
inline tinygltf::Model read_glb(const std::filesystem::path& path) {
  tinygltf::Model g;
  tinygltf::TinyGLTF loader;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&g, &err, &warn, path.string())) << err;
  return g;
}

// An accessor's elements as doubles (#count by its component count), sparse ones included: the
// base (zeros without a bufferView), then the sparse values at their indices.
inline std::vector<std::vector<double>> elements(const tinygltf::Model& g, int index) {
  const tinygltf::Accessor& a = g.accessors[index];
  const int comps = tinygltf::GetNumComponentsInType(a.type);
  std::vector<std::vector<double>> out(a.count, std::vector<double>(comps, 0.0));
  auto component = [&](const unsigned char* p, int type) -> double {
    if (type == TINYGLTF_COMPONENT_TYPE_FLOAT) return *reinterpret_cast<const float*>(p);
    if (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) return *p;
    if (type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) return *reinterpret_cast<const uint16_t*>(p);
    return *reinterpret_cast<const uint32_t*>(p);
  };
  const int size = tinygltf::GetComponentSizeInBytes(a.componentType);
  if (a.bufferView >= 0) {
    const tinygltf::BufferView& v = g.bufferViews[a.bufferView];
    const unsigned char* p = g.buffers[v.buffer].data.data() + v.byteOffset + a.byteOffset;
    for (size_t i = 0; i < a.count; ++i)
      for (int c = 0; c < comps; ++c) out[i][c] = component(p + (i * comps + c) * size, a.componentType);
  }
  if (a.sparse.isSparse) {
    const tinygltf::BufferView& iv = g.bufferViews[a.sparse.indices.bufferView];
    const tinygltf::BufferView& vv = g.bufferViews[a.sparse.values.bufferView];
    const unsigned char* ip = g.buffers[iv.buffer].data.data() + iv.byteOffset + a.sparse.indices.byteOffset;
    const unsigned char* vp = g.buffers[vv.buffer].data.data() + vv.byteOffset + a.sparse.values.byteOffset;
    const int isize = tinygltf::GetComponentSizeInBytes(a.sparse.indices.componentType);
    for (int k = 0; k < a.sparse.count; ++k) {
      const size_t i = size_t(component(ip + k * isize, a.sparse.indices.componentType));
      for (int c = 0; c < comps; ++c) out[i][c] = component(vp + (k * comps + c) * size, a.componentType);
    }
  }
  return out;
}

inline std::vector<Vec3> vec3s(const tinygltf::Model& g, int index) {
  std::vector<Vec3> V;
  for (const auto& e : elements(g, index)) V.push_back({e[0], e[1], e[2]});
  return V;
}

inline const tinygltf::Mesh* mesh_named(const tinygltf::Model& g, const std::string& name) {
  for (const auto& m : g.meshes)
    if (m.name == name) return &m;
  return nullptr;
}

// The Khronos validator's verdict on `file` (tools/gltf_validate.js; its report goes to `report`
// too): its exit status (0 valid; 2 or 127 not installed) and what it said.
struct Verdict {
  int status = -1;
  std::string said;
  bool clean() const { return status == 0 && said.find(": 0 errors, 0 warnings") != std::string::npos; }
};
inline Verdict validate_gltf(const std::filesystem::path& file, const std::filesystem::path& report) {
  const std::string cmd = "node " + std::string(FACESCULPT_SOURCE_DIR) + "/tools/gltf_validate.js " + file.string() +
                          " > " + report.string() + " 2>&1";
  const int st = std::system(cmd.c_str());
  std::ifstream in(report);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, std::string((std::istreambuf_iterator<char>(in)), {})};
}

}  // namespace facesculpt
