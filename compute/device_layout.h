// The model as the kernels read it (docs/design.md#vulkan): flat arrays, one per storage
// buffer, in the shapes compute/common.glsl declares. Pure CPU; VulkanSolver uploads them
// once. Shapes: K patches, V face vertices, M modes, E entries (every patch's local vertices,
// patch after patch: entry e of patch k is local vertex e - patch_info[4k]), P neighbouring
// patch pairs (a < b), S anatomical samples (grouped by patch), T triangles.
#pragma once

#include <cstdint>
#include <vector>

#include "model/model.h"
#include "result.h"

namespace facesculpt {

struct DeviceLayout {
  uint32_t K = 0, M = 0, V = 0, E = 0, S = 0, P = 0;
  uint32_t N = 0;   // 6 + M unknowns per patch (d theta, d t, d alpha)
  uint32_t NP = 0;  // N rounded up to a multiple of 4: the row stride of H's blocks on the device
                    // and each patch's stride in the CG vectors, so that rows are vec4 fetches
  uint32_t PS = 0;  // 12 + M floats of parameters per patch (R row-major, t, alpha)
  uint32_t SD = 0;  // 1 + 7 M floats per sample
  uint32_t NB = 0;  // bone coefficients: the skull's modes, then the jaw's

  std::vector<uint32_t> patch_info;    // K x 4: first entry, entry count, first sample, sample count
  std::vector<float> entry_mean;       // E x 4: U (xyz, relative to the centroid), blend weight
  std::vector<float> entry_modes;      // E x M x 4: D's column m at the entry (xyz, w 0)
  std::vector<uint32_t> entry_info;    // E x 2: face vertex, patch
  std::vector<uint32_t> owner_offset;  // V + 1: vertex v's entries are owner_entry[o0, o1)
  std::vector<uint32_t> owner_entry;   // E, ascending patch per vertex
  std::vector<uint32_t> pair_info;     // P x 4: a, b, first shared, shared count
  std::vector<uint32_t> pair_shared;   // x 2: the shared vertex's entry in a, in b
  // H's block rows (CSR): row k's blocks are block_col[2 block_row[k] ...), (column patch,
  // block index) by column. Block k < K is H_kk; K + 2p is H_ab of pair p, K + 2p + 1 H_ba.
  std::vector<uint32_t> block_row;          // K + 1
  std::vector<uint32_t> block_col;          // (K + 2P) x 2
  std::vector<uint32_t> sample_info;        // S x 4: entry, patch, 0, 0
  std::vector<float> sample_data;           // S x SD: thickness, d_thickness (M), d_point (3M), d_normal (3M)
  std::vector<float> inv_variance;          // K x M: 1 / variance (1 where the variance is 0)
  std::vector<uint32_t> triangles;          // T x 4: a, b, c, 0
  std::vector<uint32_t> vertex_tri_offset;  // V + 1
  std::vector<uint32_t> vertex_tri;         // 3T: the triangles around each vertex
  // The overlap term's moments (overlap_moments): (K + P) x MS(), patch k's at k (its own
  // vertices, each weighing its owners - 1), pair p's at K + p (the vertices a and b share).
  std::vector<float> overlap_moments;
  std::vector<int> sample_order;  // S: device sample j is model sample sample_order[j]
  uint64_t overlap_rows = 0;      // E_O residual rows: 3 per pair of patches sharing a vertex

  // Vertex v's owners as (patch, local index), in owner_entry's order.
  template <class F>
  void for_each_owner(uint32_t v, F&& f) const {
    for (uint32_t o = owner_offset[v]; o < owner_offset[v + 1]; ++o) {
      const uint32_t e = owner_entry[o], k = entry_info[2 * e + 1];
      f(k, e - patch_info[4 * k]);
    }
  }
  uint32_t owner_count(uint32_t v) const { return owner_offset[v + 1] - owner_offset[v]; }
  uint32_t moment_size() const;    // MS = 4 (3 L^2 + 2 L + 1) floats per moment record, L = M + 1
  uint32_t vertex_groups() const;  // workgroups of the per-vertex kernels
  uint32_t partial_count() const;  // energy partial sums: one per patch, one per vertex group
  // The bones buffer (common.glsl's BI_* and BW_*): the floats the host writes per solve with
  // the bones as unknowns (header, c0, g_a, H_a, then per sample and coefficient the vec4s
  // Pb and Pn from float bone_jacobian_offset()), and the whole buffer with what the kernels
  // write after them.
  uint32_t bone_jacobian_offset() const;
  uint32_t bone_input_floats() const;
  uint32_t bone_floats() const;
  // NBP: the row stride of the border B and of W in that buffer, NB rounded up to 4 floats.
  uint32_t bone_row_stride() const;
};

// Refuses models the kernels cannot take: no patches, 0 or more than gpu::kMaxModes modes.
// (Models with more than gpu::kMaxBones bone coefficients are taken; their bones stay fixed.)
Result<DeviceLayout> make_device_layout(const Model& model);

// The moments from which the kernels assemble the overlap's blocks of H without a pass over
// the vertices (docs/design.md#overlap-moments). With w^0 = U and w^(m+1) = D's column m at an
// entry (entry_mean, entry_modes), so that u = U + D alpha = sum_i beta_i w^i with
// beta = (1, alpha), a record over vertex pairs (entry ea of patch a, entry eb of patch b) with
// weights s holds, in vec4s (xyz used, w 0) so that the kernels fetch a row at a time,
//   X_ij = sum s w^i(eb) w^j(ea)^T   L x L 3 x 3 matrices: row r at vec4 3 (i L + j) + r
//   ga_j = sum s w^j(ea)             at vec4 3 L^2 + j
//   gb_i = sum s w^i(eb)             at vec4 3 L^2 + L + i
//   n    = sum s                     at vec4 3 L^2 + 2 L (x)
// Patch k's record pairs each entry with itself, s = owners - 1 (0 for a vertex only k owns);
// pair p's pairs the shared vertices' entries, s = 1. Accumulated in double.
std::vector<float> overlap_moments(const DeviceLayout& layout);

// E x 4 entry means and blend weights of `model` (entry_mean again, after baking changed the
// patch means in place).
std::vector<float> pack_entry_means(const Model& model);

}  // namespace facesculpt
