// Deformation transfer (Sumner and Popovic 2004; docs/design.md#expressions): a deformation
// given as one gradient per triangle, carried onto another surface by the displacement whose
// own gradients match them best in least squares, with some vertices held.
#pragma once

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <memory>
#include <vector>

#include "mesh.h"
#include "model/expression.h"
#include "result.h"

namespace facesculpt {

// The gradient of each triangle's deformation from `rest` to `deformed` (#T 3 x 3 matrices,
// Sumner and Popovic's [v2-v1, v3-v1, n] frames with n the unit normal): G * rest edge = deformed edge.
std::vector<Eigen::Matrix3d> deformation_gradients(const std::vector<Vec3>& rest, const std::vector<Vec3>& deformed,
                                                   const std::vector<Triangle>& T);

class DeformationTransfer {
 public:
  // V  #V positions of the surface the deformation goes onto; T  its triangles; held  #V, 1 for
  // vertices that stay (at least one per connected part, or the solve is not unique);
  // anchor_weight  #V or empty: w_v >= 0 of a soft pull of d_v toward a given displacement.
  static Result<DeformationTransfer> make(const std::vector<Vec3>& V, const std::vector<Triangle>& T,
                                          const std::vector<char>& held, const std::vector<double>& anchor_weight = {});

  // G  #T gradients (the identity for a triangle the deformation leaves alone). The
  // displacement d (#V, zero on held vertices) minimizing
  //   sum_t area_t |(E_t + D_t) - G_t E_t|^2_{M_t},  M_t = (E_t^T E_t)^-1,
  // with E_t the triangle's 3 x 2 edge matrix and D_t that of d: the gradient of the displaced
  // surface closest to G_t per unit area (the cotangent Laplacian's normal equations), plus
  // sum_v w_v |d_v - a_v|^2 for the anchors a (#V, or empty when make had no weights).
  std::vector<Vec3> displacement(const std::vector<Eigen::Matrix3d>& G, const std::vector<Vec3>& anchor = {}) const;

 private:
  std::vector<Vec3> V_;
  std::vector<Triangle> T_;
  std::vector<int> free_index_;          // #V: index among the free vertices, or -1
  std::vector<Eigen::Matrix2d> metric_;  // #T area_t * M_t
  std::vector<double> anchor_weight_;    // #V or empty
  std::shared_ptr<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>> solver_;
};

// The anchor weights (#vertex_count) that hold the rims of a face's openings (its
// opening_loops) to given offsets: the pull that keeps lids and lips that meet in a deformation
// meeting (docs/design.md#expressions).
std::vector<double> rim_pull(size_t vertex_count, const std::vector<std::vector<int>>& rims);

// Expressions of the face `from` carried onto `to` (same topology, polygons F): per expression
// the displacement whose gradients match the expression's on `from`, the openings' rims pulled
// (docs/design.md#expressions), the vertices that no expression moves by 0.01 mm held, offsets
// under 0.01 mm zeroed.
Result<std::vector<Expression>> carry_expressions(const std::vector<Vec3>& from, const std::vector<Vec3>& to,
                                                  const std::vector<std::vector<int>>& F,
                                                  const std::vector<Expression>& expressions);

}  // namespace facesculpt
