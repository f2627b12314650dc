// The CPU reference's evaluation of the ALM energy and its Gauss-Newton normal equations
// (docs/design.md#cpu-assembly): the E, H = J^T J and g = J^T r that AlmProblem's residual
// blocks give, with the overlap term (the bulk of the rows) taken per vertex, as the Vulkan
// kernels take it. For a vertex v held by c_v patches with predictions x_i and mean xbar_v,
//   E_O = w_O sum_{i<j} |x_i - x_j|^2 = w_O c_v sum_i |x_i - xbar_v|^2,
//   H_aa += w_O (c_v - 1) J_a^T J_a,   H_ab += -w_O J_a^T J_b (a != b),
//   g_a  += w_O c_v J_a^T (x_a - xbar_v),
// with J_a = [-[R_a u]x, I, R_a D_a] the 3 x n Jacobian of x_a. The Jacobian rows of a patch
// (and of each pair's shared vertices) are stacked into tall matrices so that Eigen's matrix
// products do the work, and block rows are spread over threads. The other terms (positions,
// projections, anatomy, Tikhonov: a few per cent of the rows) are AlmProblem's own blocks.
// Results do not depend on the thread count: every sum is taken in a fixed order.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "solver/alm_problem.h"
#include "solver/gauss_newton.h"

namespace facesculpt {

// Which patches hold which vertices, for the per-vertex overlap term: fixed for a model's
// patch layout, so solves on one model share it.
struct OverlapTopology {
  // Entry e is vertex entry_vertex[e] as seen from one patch; patch k's entries are
  // [entry_offset[k], entry_offset[k + 1]), in the order of its vertex list.
  std::vector<int> entry_offset;  // K + 1
  std::vector<int> entry_vertex;  // E
  std::vector<int> entry_patch;   // E
  std::vector<int> entry_owners;  // E: c_v of the entry's vertex
  // Vertex v's entries: owner_entry[owner_offset[v] .. owner_offset[v + 1]).
  std::vector<int> owner_offset;  // #V + 1
  std::vector<int> owner_entry;   // E
  // Patch pairs a < b that share vertices, ordered by a then b; pair p's shared vertices are
  // shared[pair_offset[p] .. pair_offset[p + 1]) as (entry in a, entry in b).
  std::vector<std::array<int, 2>> pairs;   // P
  std::vector<int> pair_offset;            // P + 1
  std::vector<std::array<int, 2>> shared;  // sum over vertices of c_v (c_v - 1) / 2
  std::vector<int> patch_pairs;            // K + 1: patch a's pairs (as a) [patch_pairs[a], patch_pairs[a + 1])
  uint64_t fingerprint = 0;                // of the patches' vertex lists (overlap_fingerprint)
};

// A hash of the model's patch layout: equal for models whose OverlapTopology is the same.
uint64_t overlap_fingerprint(const Model& model);
OverlapTopology overlap_topology(const Model& model);

// The per-entry arrays an assembly fills, kept by its caller between solves (at the paper's
// scale they are tens of MB, and fresh ones would be paged in on every solve).
struct AlmWorkspace {
  Eigen::MatrixXd x;     // 3 x E predictions
  Eigen::MatrixXd p;     // 3 x E: R u
  Eigen::MatrixXd B;     // 3 x EM: R D; patch k's n_k M columns from entry_offset[k] M on,
                         // entry i's mode m at column i + m n_k
  Eigen::MatrixXd xbar;  // 3 x #V: mean of a vertex's predictions
};

struct OverlapMoments;

class AlmAssembly {
 public:
  // `topology` must be overlap_topology(model); it, `workspace` and `moments` outlive the
  // assembly; threads >= 1. With `moments` (overlap_moments(model, topology)) the overlap's
  // blocks of H come from them (add_overlap_block), else per vertex as above; g's overlap part
  // is per vertex either way.
  AlmAssembly(const Model& model, const BoneState& bones, const ConstraintSet& constraints,
              const OverlapTopology& topology, AlmWorkspace* workspace, int threads,
              const OverlapMoments* moments = nullptr);

  int residual_count() const;  // as AlmProblem's with the overlap as pairs
  double energy(const std::vector<PatchParams>& params);
  // H (with normal_equations_structure's blocks) and g at params; with the bones as unknowns
  // also H's border and corner and g's last C entries, at the coefficients last set.
  void normal_equations(const std::vector<PatchParams>& params, BlockSparseMatrix* H, Eigen::VectorXd* g);
  // The bones as unknowns (AlmProblem's): the coefficients the next energy and normal
  // equations are taken at, and the skin the released samples' bone side reads.
  void set_bone_coefficients(const Eigen::VectorXd& c) { others_.set_bone_coefficients(c); }
  void anchor_released(const std::vector<PatchParams>& start) { others_.anchor_released(start); }

 private:
  // x_ at params (and the Jacobian parts p_ = R u, B_ = R D if asked), then xbar_.
  void predict(const std::vector<PatchParams>& params, bool jacobians);
  // Rows r .. r + 2 of A: `scale` J_e.
  template <class Matrix>
  void jacobian_rows(int e, double scale, Matrix* A, int r) const;
  double overlap_energy() const;

  const Model& model_;
  const OverlapTopology& topo_;
  const OverlapMoments* moments_;
  AlmProblem others_;                          // every term but the overlap
  std::vector<std::vector<int>> patch_terms_;  // per patch: its terms in others_.terms()
  double w_overlap_ = 0;
  int threads_ = 1, n_ = 0, M_ = 0;
  Eigen::MatrixXd &x_, &p_, &B_, &xbar_;  // the workspace's
};

}  // namespace facesculpt
