#include "model/deformation_transfer.h"

#include <Eigen/Geometry>
#include <memory>

namespace facesculpt {
namespace {

using Edges = Eigen::Matrix<double, 3, 2>;

// D: a triangle's corner values (a, b, c) to its two edges (b - a, c - a).
const Eigen::Matrix<double, 3, 2> kCornersToEdges = (Eigen::Matrix<double, 3, 2>() << -1, -1, 1, 0, 0, 1).finished();

Edges edges(const std::vector<Vec3>& V, const Triangle& t) {
  Edges E;
  E << V[t.b] - V[t.a], V[t.c] - V[t.a];
  return E;
}

Eigen::Matrix3d frame(const std::vector<Vec3>& V, const Triangle& t) {
  Eigen::Matrix3d F;
  Edges E = edges(V, t);
  F << E, E.col(0).cross(E.col(1)).normalized();
  return F;
}

}  // namespace

std::vector<Eigen::Matrix3d> deformation_gradients(const std::vector<Vec3>& rest, const std::vector<Vec3>& deformed,
                                                   const std::vector<Triangle>& T) {
  std::vector<Eigen::Matrix3d> G(T.size());
  for (size_t t = 0; t < T.size(); ++t) {
    const Eigen::Matrix3d R = frame(rest, T[t]);
    G[t] = std::abs(R.determinant()) > 1e-12 ? Eigen::Matrix3d(frame(deformed, T[t]) * R.inverse())
                                             : Eigen::Matrix3d::Identity();
  }
  return G;
}

Result<DeformationTransfer> DeformationTransfer::make(const std::vector<Vec3>& V, const std::vector<Triangle>& T,
                                                      const std::vector<char>& held,
                                                      const std::vector<double>& anchor_weight) {
  if (held.size() != V.size()) return fail("deformation transfer: one held flag per vertex expected");
  if (!anchor_weight.empty() && anchor_weight.size() != V.size())
    return fail("deformation transfer: one anchor weight per vertex expected");
  DeformationTransfer d;
  d.V_ = V;
  d.T_ = T;
  d.free_index_.assign(V.size(), -1);
  int n = 0;
  for (size_t v = 0; v < V.size(); ++v)
    if (!held[v]) d.free_index_[v] = n++;
  d.metric_.resize(T.size());
  // K = sum_t D_t (area_t M_t) D_t^T over the free vertices, D_t the 3 x 2 map from a
  // triangle's corner values to its two edges.
  std::vector<Eigen::Triplet<double>> trip;
  const Eigen::Matrix<double, 3, 2>& D = kCornersToEdges;
  for (size_t t = 0; t < T.size(); ++t) {
    const Edges E = edges(V, T[t]);
    const Eigen::Matrix2d EtE = E.transpose() * E;
    const double area = 0.5 * E.col(0).cross(E.col(1)).norm();
    d.metric_[t] = (area > 1e-12 && std::abs(EtE.determinant()) > 1e-18) ? Eigen::Matrix2d(area * EtE.inverse())
                                                                         : Eigen::Matrix2d::Zero();
    const Eigen::Matrix3d K = D * d.metric_[t] * D.transpose();
    const int c[3] = {T[t].a, T[t].b, T[t].c};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        int fi = d.free_index_[c[i]], fj = d.free_index_[c[j]];
        if (fi >= 0 && fj >= 0) trip.emplace_back(fi, fj, K(i, j));
      }
  }
  d.anchor_weight_ = anchor_weight;
  for (size_t v = 0; v < anchor_weight.size(); ++v)
    if (int f = d.free_index_[v]; f >= 0 && anchor_weight[v] > 0) trip.emplace_back(f, f, anchor_weight[v]);
  Eigen::SparseMatrix<double> K(n, n);
  K.setFromTriplets(trip.begin(), trip.end());
  d.solver_ = std::make_shared<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>>(K);
  if (d.solver_->info() != Eigen::Success)
    return fail("deformation transfer: the system is singular (a part of the surface has no held vertex)");
  return d;
}

std::vector<Vec3> DeformationTransfer::displacement(const std::vector<Eigen::Matrix3d>& G,
                                                    const std::vector<Vec3>& anchor) const {
  const Eigen::Matrix<double, 3, 2>& D = kCornersToEdges;
  const int n = static_cast<int>(solver_->rows());
  // b = sum_t D_t (area_t M_t) ((G_t - I) E_t)^T: the edge change each triangle asks for.
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(n, 3);
  for (size_t t = 0; t < T_.size(); ++t) {
    const Edges want = (G[t] - Eigen::Matrix3d::Identity()) * edges(V_, T_[t]);
    const Eigen::Matrix<double, 3, 3> r = D * metric_[t] * want.transpose();  // corner x xyz
    const int c[3] = {T_[t].a, T_[t].b, T_[t].c};
    for (int i = 0; i < 3; ++i)
      if (int f = free_index_[c[i]]; f >= 0) b.row(f) += r.row(i);
  }
  if (anchor.size() == anchor_weight_.size())
    for (size_t v = 0; v < anchor.size(); ++v)
      if (int f = free_index_[v]; f >= 0) b.row(f) += anchor_weight_[v] * anchor[v].transpose();
  const Eigen::MatrixXd x = solver_->solve(b);
  std::vector<Vec3> out(V_.size(), Vec3::Zero());
  for (size_t v = 0; v < V_.size(); ++v)
    if (int f = free_index_[v]; f >= 0) out[v] = x.row(f).transpose();
  return out;
}

std::vector<double> rim_pull(size_t vertex_count, const std::vector<std::vector<int>>& rims) {
  // Against the cotangent weights' order 1: the rim follows its offsets within a fraction of a
  // millimetre (2.5 mm of a blink left open without it, 0.7 mm with it).
  constexpr double kRimPull = 10;
  std::vector<double> w(vertex_count, 0.0);
  for (const auto& loop : rims)
    for (int v : loop) w[v] = kRimPull;
  return w;
}

Result<std::vector<Expression>> carry_expressions(const std::vector<Vec3>& from, const std::vector<Vec3>& to,
                                                  const std::vector<std::vector<int>>& F,
                                                  const std::vector<Expression>& expressions) {
  if (expressions.empty()) return expressions;
  const size_t nv = from.size();
  if (to.size() != nv) return fail("expressions: the two faces differ in vertex count");
  std::vector<char> held(nv, 1);
  for (const Expression& e : expressions) {
    if (e.delta.size() != nv) return fail("expressions: " + e.name + " has not one offset per vertex");
    for (size_t v = 0; v < nv; ++v)
      if (e.delta[v].norm() >= 0.01) held[v] = 0;
  }
  const std::vector<Triangle> T = triangulate(F);
  const auto rims = opening_loops(to, F);
  auto dt = DeformationTransfer::make(to, T, held, rim_pull(nv, rims));
  if (!dt) return dt;
  // A rim vertex that the expression moves goes where the similarity that carries its rim from
  // `from` onto `to` puts its position in the expression, so lids that meet on `from` meet on
  // `to` whatever its eyes' shape (the same offsets left a held-out subject's eye 2 mm open after
  // a blink); one that it leaves stays: a = s R d + alpha (T(from) - to), alpha = min(1, |d| / 1 mm)
  // (T(from) - to is the rim's misfit to a similarity: every shape would carry it otherwise).
  std::vector<Eigen::Matrix4d> carry(rims.size());
  for (size_t r = 0; r < rims.size(); ++r) {
    Eigen::Matrix3Xd A(3, rims[r].size()), B(3, rims[r].size());
    for (size_t k = 0; k < rims[r].size(); ++k) {
      A.col(k) = from[rims[r][k]];
      B.col(k) = to[rims[r][k]];
    }
    carry[r] = Eigen::umeyama(A, B, true);
  }
  std::vector<Expression> out;
  std::vector<Vec3> moved(nv), anchor(nv, Vec3::Zero());
  for (const Expression& e : expressions) {
    for (size_t v = 0; v < nv; ++v) moved[v] = from[v] + e.delta[v];
    for (size_t r = 0; r < rims.size(); ++r)
      for (int v : rims[r]) {
        const Eigen::Matrix3d sR = carry[r].block<3, 3>(0, 0);
        const Vec3 misfit = sR * from[v] + carry[r].block<3, 1>(0, 3) - to[v];
        anchor[v] = sR * e.delta[v] + std::min(1.0, e.delta[v].norm()) * misfit;
      }
    std::vector<Vec3> d = dt->displacement(deformation_gradients(from, moved, T), anchor);
    // The solve's far tails (its smooth residue across the whole free region) are zeroed under
    // 10 um, the size under which a vertex is held: what a shape leaves alone stays untouched,
    // and sparse in a model file or a glTF.
    for (Vec3& x : d)
      if (x.cwiseAbs().maxCoeff() < 0.01) x.setZero();
    out.push_back({e.name, std::move(d)});
  }
  return out;
}

}  // namespace facesculpt
