// The overlap term's blocks of the Gauss-Newton H from moments (docs/design.md#overlap-moments):
// every entry of sum_v s_v J_a^T J_b is bilinear in the two patches' shape vectors, so the sum
// over the shared vertices is a contraction of the parameters with sums that do not depend on
// them. The CPU reference and the Vulkan kernels (compute/assembly.glsl) assemble the same H so.
#pragma once

#include <vector>

#include "mesh.h"
#include "solver/alm_assembly.h"
#include "solver/solver.h"

namespace facesculpt {

// With w^0 = U (a vertex's mean, relative to its patch's centroid) and w^(m+1) = D's column m
// at the vertex, L = M + 1, per record: patch k's own at k (s_v = c_v - 1 over its vertices,
// c_v the vertex's patch count), pair p of the topology at K + p (s_v = 1 over the vertices the
// pair (a, b) shares):
//   X_ij = sum s w_b^i w_a^jT    (3 x 3; i, j < L)
//   ga_i = sum s w_a^i,  gb_i = sum s w_b^i,  n = sum s.
struct OverlapMoments {
  int L = 0;
  std::vector<Eigen::Matrix3d> X;  // (K + P) L^2: record r's X_ij at r L^2 + i L + j
  std::vector<Vec3> ga, gb;        // (K + P) L: record r's at r L + i
  std::vector<double> n;           // K + P
};

// In double, over `threads` threads; the result does not depend on their count.
OverlapMoments overlap_moments(const Model& model, const OverlapTopology& topology, int threads);

// H (N x N, N = 6 + M: rotation, translation, modes) += scale sum_v s_v J_a^T J_b over record
// r, where J = [-[y]x, I, R D] is a vertex's 3 x N Jacobian on its patch, y = R u, u = U + D alpha:
//   rotation-rotation  tr(S) I - S,  S = sum_ij beta_b,i beta_a,j R_b X_ij R_a^T  (beta = (1, alpha))
//   rotation-mode j    sum_i beta_a,i axial(R_b X_ji R_a^T),  axial(Z) = sum p x q for Z = sum q p^T
//   mode-mode          tr(R_b X_ji R_a^T)
//   rotation-translation [R_a sum beta_a ga]x,  translation-mode R_b gb_j,  translation n I
// and their mirror images across the diagonal.
void add_overlap_block(const OverlapMoments& moments, int record, const PatchParams& a, const PatchParams& b,
                       double scale, Eigen::MatrixXd* H);

}  // namespace facesculpt
