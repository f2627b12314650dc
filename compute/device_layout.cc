#include "device_layout.h"

#include <Eigen/Core>
#include <algorithm>
#include <string>
#include <utility>

#include "mesh.h"
#include "shader_interface.h"

namespace facesculpt {
namespace {

// Entries, their owners per vertex, and the patch ranges of patch_info.
void pack_entries(const Model& model, DeviceLayout* L) {
  const uint32_t K = L->K, M = L->M;
  L->patch_info.assign(size_t(K) * 4, 0);
  uint32_t entries = 0;
  for (uint32_t k = 0; k < K; ++k) {
    L->patch_info[4 * k] = entries;
    L->patch_info[4 * k + 1] = uint32_t(model.patches[k].vertices.size());
    entries += L->patch_info[4 * k + 1];
  }
  L->E = entries;
  L->entry_mean = pack_entry_means(model);
  L->entry_modes.assign(size_t(L->E) * M * 4, 0.0f);
  L->entry_info.resize(size_t(L->E) * 2);
  std::vector<std::vector<uint32_t>> owners(L->V);
  for (uint32_t k = 0; k < K; ++k) {
    const Patch& p = model.patches[k];
    for (size_t i = 0; i < p.vertices.size(); ++i) {
      const uint32_t e = L->patch_info[4 * k] + uint32_t(i);
      for (uint32_t m = 0; m < M; ++m)
        for (int c = 0; c < 3; ++c) L->entry_modes[(size_t(e) * M + m) * 4 + c] = float(p.modes(3 * i + c, m));
      L->entry_info[2 * e] = uint32_t(p.vertices[i]);
      L->entry_info[2 * e + 1] = k;
      owners[p.vertices[i]].push_back(e);
    }
  }
  L->owner_offset.assign(L->V + 1, 0);
  L->owner_entry.reserve(L->E);
  for (uint32_t v = 0; v < L->V; ++v) {
    L->owner_offset[v + 1] = L->owner_offset[v] + uint32_t(owners[v].size());
    L->owner_entry.insert(L->owner_entry.end(), owners[v].begin(), owners[v].end());
    const uint64_t c = owners[v].size();
    if (c > 1) L->overlap_rows += 3 * c * (c - 1) / 2;  // a residual per pair of owners
  }
}

// Neighbouring pairs, the vertices they share, and the block structure of H.
void pack_pairs(const Model& model, DeviceLayout* L) {
  const uint32_t K = L->K;
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> row_blocks(K);  // (column patch, block)
  for (uint32_t k = 0; k < K; ++k) row_blocks[k].push_back({k, k});
  for (uint32_t a = 0; a < K; ++a)
    for (int bn : model.patches[a].neighbours) {
      const uint32_t b = uint32_t(bn);
      if (b <= a) continue;
      const auto& va = model.patches[a].vertices;
      const auto& vb = model.patches[b].vertices;
      const uint32_t offset = uint32_t(L->pair_shared.size() / 2);
      for (size_t i = 0, j = 0; i < va.size() && j < vb.size();) {  // both ascending: a merge
        if (va[i] < vb[j]) ++i;
        else if (vb[j] < va[i]) ++j;
        else {
          L->pair_shared.push_back(L->patch_info[4 * a] + uint32_t(i++));
          L->pair_shared.push_back(L->patch_info[4 * b] + uint32_t(j++));
        }
      }
      const uint32_t p = uint32_t(L->pair_info.size() / 4);
      L->pair_info.insert(L->pair_info.end(), {a, b, offset, uint32_t(L->pair_shared.size() / 2) - offset});
      row_blocks[a].push_back({b, K + 2 * p});
      row_blocks[b].push_back({a, K + 2 * p + 1});
    }
  L->P = uint32_t(L->pair_info.size() / 4);
  L->block_row.assign(K + 1, 0);
  for (uint32_t k = 0; k < K; ++k) {
    std::sort(row_blocks[k].begin(), row_blocks[k].end());
    L->block_row[k + 1] = L->block_row[k] + uint32_t(row_blocks[k].size());
    for (auto [c, b] : row_blocks[k]) L->block_col.insert(L->block_col.end(), {c, b});
  }
}

// Samples grouped by patch (stable: a patch's samples keep the model's order), their data
// and the patch ranges.
void pack_samples(const Model& model, DeviceLayout* L) {
  const uint32_t M = L->M;
  L->sample_order.resize(L->S);
  for (uint32_t j = 0; j < L->S; ++j) L->sample_order[j] = int(j);
  std::stable_sort(L->sample_order.begin(), L->sample_order.end(),
                   [&](int x, int y) { return model.samples[x].patch < model.samples[y].patch; });
  L->sample_info.assign(size_t(L->S) * 4, 0);
  L->sample_data.resize(size_t(L->S) * L->SD);
  for (uint32_t j = 0; j < L->S; ++j) {
    const AnatomicalSample& s = model.samples[L->sample_order[j]];
    L->sample_info[4 * j] = L->patch_info[4 * s.patch] + uint32_t(s.local);
    L->sample_info[4 * j + 1] = uint32_t(s.patch);
    float* d = L->sample_data.data() + size_t(j) * L->SD;
    d[0] = float(s.thickness);
    for (uint32_t m = 0; m < M; ++m) {
      d[1 + m] = float(s.d_thickness[m]);
      for (int c = 0; c < 3; ++c) {
        d[1 + M + 3 * m + c] = float(s.d_point(c, m));
        d[1 + 4 * M + 3 * m + c] = float(s.d_normal(c, m));
      }
    }
    uint32_t& first = L->patch_info[4 * s.patch + 2];
    if (L->patch_info[4 * s.patch + 3]++ == 0) first = j;
  }
  L->inv_variance.resize(size_t(L->K) * M);
  for (uint32_t k = 0; k < L->K; ++k)
    for (uint32_t m = 0; m < M; ++m) {
      const double var = model.patches[k].variance[m];
      L->inv_variance[k * M + m] = float(var > 0 ? 1.0 / var : 1.0);
    }
}

// Triangles and the ones around each vertex, for the normals.
void pack_triangles(const Model& model, DeviceLayout* L) {
  const std::vector<Triangle> tris = triangulate(model.faces);
  L->triangles.assign(tris.size() * 4, 0);
  std::vector<std::vector<uint32_t>> around(L->V);
  for (size_t t = 0; t < tris.size(); ++t) {
    L->triangles[4 * t] = tris[t].a;
    L->triangles[4 * t + 1] = tris[t].b;
    L->triangles[4 * t + 2] = tris[t].c;
    for (int v : {tris[t].a, tris[t].b, tris[t].c}) around[v].push_back(uint32_t(t));
  }
  L->vertex_tri_offset.assign(L->V + 1, 0);
  for (uint32_t v = 0; v < L->V; ++v) {
    L->vertex_tri_offset[v + 1] = L->vertex_tri_offset[v] + uint32_t(around[v].size());
    L->vertex_tri.insert(L->vertex_tri.end(), around[v].begin(), around[v].end());
  }
}

}  // namespace

uint32_t DeviceLayout::moment_size() const {
  const uint32_t l = M + 1;
  return 4 * (3 * l * l + 2 * l + 1);
}

std::vector<float> overlap_moments(const DeviceLayout& L) {
  const uint32_t l = L.M + 1, MS = L.moment_size();
  std::vector<float> out(size_t(L.K + L.P) * MS);
  // w^i at entry e
  auto w = [&](uint32_t e, uint32_t i) {
    const float* f = i == 0 ? &L.entry_mean[4 * size_t(e)] : &L.entry_modes[(size_t(e) * L.M + i - 1) * 4];
    return Eigen::Vector3d(f[0], f[1], f[2]);
  };
  std::vector<double> acc(MS);
  const uint32_t ga = 4 * 3 * l * l, gb = ga + 4 * l, n = gb + 4 * l;  // float offsets
  auto add = [&](uint32_t ea, uint32_t eb, double s) {
    for (uint32_t i = 0; i < l; ++i) {
      const Eigen::Vector3d wb = w(eb, i);
      for (uint32_t j = 0; j < l; ++j) {
        const Eigen::Vector3d wa = w(ea, j);
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) acc[4 * (3 * (i * l + j) + r) + c] += s * wb[r] * wa[c];
      }
      for (int r = 0; r < 3; ++r) {
        acc[ga + 4 * i + r] += s * w(ea, i)[r];
        acc[gb + 4 * i + r] += s * wb[r];
      }
    }
    acc[n] += s;
  };
  auto store = [&](uint32_t record) {
    std::copy(acc.begin(), acc.end(), out.begin() + size_t(record) * MS);
    std::fill(acc.begin(), acc.end(), 0.0);
  };
  for (uint32_t k = 0; k < L.K; ++k) {
    for (uint32_t e = L.patch_info[4 * k]; e < L.patch_info[4 * k] + L.patch_info[4 * k + 1]; ++e) {
      const uint32_t c = L.owner_count(L.entry_info[2 * e]);
      if (c >= 2) add(e, e, double(c - 1));
    }
    store(k);
  }
  for (uint32_t p = 0; p < L.P; ++p) {
    const uint32_t first = L.pair_info[4 * p + 2], count = L.pair_info[4 * p + 3];
    for (uint32_t i = first; i < first + count; ++i) add(L.pair_shared[2 * i], L.pair_shared[2 * i + 1], 1.0);
    store(L.K + p);
  }
  return out;
}

uint32_t DeviceLayout::vertex_groups() const { return (V + gpu::kVertexGroup - 1) / gpu::kVertexGroup; }
uint32_t DeviceLayout::partial_count() const { return K + vertex_groups(); }
uint32_t DeviceLayout::bone_jacobian_offset() const { return (4 + 2 * NB + NB * NB + 3) / 4 * 4; }
uint32_t DeviceLayout::bone_input_floats() const { return bone_jacobian_offset() + 8 * S * NB; }
uint32_t DeviceLayout::bone_row_stride() const { return (NB + 3) / 4 * 4; }
uint32_t DeviceLayout::bone_floats() const {
  const uint32_t end_gc =
      bone_input_floats() + 2 * K * N * bone_row_stride() + 2 * NB * NB + NB;  // border, W, H_c, B^T W, g_c
  return (end_gc + 3) / 4 * 4 + 4 * S * (N + NB + 1);                          // the samples' rows
}

Result<DeviceLayout> make_device_layout(const Model& model) {
  if (model.modes < 1 || model.modes > int(gpu::kMaxModes))
    return fail("vulkan solver: the model has " + std::to_string(model.modes) + " modes; 1 to " +
                std::to_string(gpu::kMaxModes) + " are supported");
  if (model.patches.empty()) return fail("vulkan solver: the model has no patches");
  DeviceLayout L;
  L.K = uint32_t(model.patches.size());
  L.M = uint32_t(model.modes);
  L.V = uint32_t(model.mean_face.size());
  L.S = uint32_t(model.samples.size());
  L.N = 6 + L.M;
  L.NP = (L.N + 3) / 4 * 4;
  L.PS = 12 + L.M;
  L.SD = 1 + 7 * L.M;
  L.NB = uint32_t(model.skull.variance.size() + model.jaw.variance.size());
  pack_entries(model, &L);
  pack_pairs(model, &L);
  pack_samples(model, &L);
  pack_triangles(model, &L);
  L.overlap_moments = overlap_moments(L);
  return L;
}

std::vector<float> pack_entry_means(const Model& model) {
  std::vector<float> out;
  for (const Patch& p : model.patches)
    for (size_t i = 0; i < p.vertices.size(); ++i)
      out.insert(out.end(), {float(p.mean(i, 0)), float(p.mean(i, 1)), float(p.mean(i, 2)), float(p.weight[i])});
  return out;
}

}  // namespace facesculpt
