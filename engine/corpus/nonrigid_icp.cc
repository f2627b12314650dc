#include "corpus/nonrigid_icp.h"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <cmath>
#include <map>
#include <set>

namespace facesculpt {
namespace {

using Row4 = Eigen::Matrix<double, 1, 4>;

// Undirected edges of the polygons, each once (i < j).
std::vector<std::pair<int, int>> edges_of(const std::vector<std::vector<int>>& F) {
  std::set<std::pair<int, int>> e;
  for (const auto& f : F)
    for (size_t k = 0; k < f.size(); ++k) {
      int a = f[k], b = f[(k + 1) % f.size()];
      e.insert({std::min(a, b), std::max(a, b)});
    }
  return {e.begin(), e.end()};
}

// Edges of the target that bound it (used by one triangle): a match on one is where the target
// stops, not where the source belongs, and is dropped.
std::set<std::pair<int, int>> boundary_edges(const std::vector<Triangle>& T) {
  std::map<std::pair<int, int>, int> count;
  for (const Triangle& t : T)
    for (auto [a, b] : {std::pair{t.a, t.b}, {t.b, t.c}, {t.c, t.a}}) ++count[{std::min(a, b), std::max(a, b)}];
  std::set<std::pair<int, int>> out;
  for (const auto& [e, n] : count)
    if (n == 1) out.insert(e);
  return out;
}

bool on_boundary(const ClosestPoint& c, const Triangle& t, const std::set<std::pair<int, int>>& boundary) {
  const int v[3] = {t.a, t.b, t.c};
  for (int k = 0; k < 3; ++k) {
    int a = v[(k + 1) % 3], b = v[(k + 2) % 3];  // the edge opposite vertex k
    if (c.barycentric[k] < 1e-6 && boundary.count({std::min(a, b), std::max(a, b)})) return true;
  }
  return false;
}

}  // namespace

Result<NonrigidIcpResult> nonrigid_icp(const Mesh& source, const std::vector<double>& weight, const Mesh& target,
                                       const std::vector<LandmarkPair>& landmarks, const NonrigidIcpOptions& opt) {
  const int n = static_cast<int>(source.V.size());
  if (static_cast<int>(weight.size()) != n) return fail("non-rigid ICP: one weight per source vertex expected");
  for (const LandmarkPair& l : landmarks)
    if (l.source < 0 || l.source >= n) return fail("non-rigid ICP: landmark vertex out of range");
  const std::vector<Triangle> T = triangulate(target.F);
  if (T.empty() || n == 0) return fail("non-rigid ICP: empty source or target");
  const TriangleBvh bvh(target.V, T);
  const auto boundary = boundary_edges(T);
  std::vector<Vec3> tn(T.size());
  for (size_t t = 0; t < T.size(); ++t)
    tn[t] = (target.V[T[t].b] - target.V[T[t].a]).cross(target.V[T[t].c] - target.V[T[t].a]).normalized();

  // Work in coordinates of order 1 (centred, 100 mm per unit), so that the stiffness weighs the
  // transforms' linear part and their translation (times gamma) alike at any head size.
  Vec3 centre = Vec3::Zero();
  for (const Vec3& p : source.V) centre += p / n;
  constexpr double kUnit = 100.0;
  auto local = [&](const Vec3& p) { return Vec3((p - centre) / kUnit); };
  std::vector<Row4> x(n);
  for (int i = 0; i < n; ++i) x[i] << local(source.V[i]).transpose(), 1.0;

  const auto edges = edges_of(source.F);
  const Eigen::Vector4d g2(1, 1, 1, opt.translation_weight * opt.translation_weight);
  // X: 4n x 3, vertex i's transform in rows 4i..4i+3 (identity to start): p_i' = x_i X_i.
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(4 * n, 3);
  for (int i = 0; i < n; ++i) X.block<3, 3>(4 * i, 0).setIdentity();

  NonrigidIcpResult out;
  out.V = source.V;
  out.match.resize(n);
  out.matched.assign(n, 0);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  bool analysed = false;
  for (double alpha : opt.stiffness) {
    for (int it = 0; it < opt.iterations; ++it) {
      // Matches of the current surface.
      const std::vector<Vec3> N = vertex_normals(out.V, source.F);
      std::vector<double> w(n, 0.0);
      for (int i = 0; i < n; ++i) {
        out.matched[i] = 0;
        out.match[i] = bvh.closest(out.V[i]);
        const ClosestPoint& c = out.match[i];
        if (weight[i] <= 0 || c.triangle < 0 || c.distance > opt.max_distance_mm) continue;
        if (N[i].dot(tn[c.triangle]) < std::cos(opt.max_normal_angle_deg * M_PI / 180)) continue;
        if (on_boundary(c, T[c.triangle], boundary)) continue;
        w[i] = weight[i];
        out.matched[i] = 1;
      }
      // Normal equations (A^T A) X = A^T B of
      //   alpha^2 sum_edges |G (X_i - X_j)|^2 + sum_i w_i |x_i X_i - u_i|^2 + beta^2 sum_l |x_l X_l - u_l|^2.
      std::vector<Eigen::Triplet<double>> trip;
      trip.reserve(16 * (n + 2 * edges.size()));
      Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(4 * n, 3);
      std::vector<Eigen::Matrix4d> diag(n, Eigen::Matrix4d::Zero());
      const double a2 = alpha * alpha;
      for (auto [i, j] : edges) {
        for (int r = 0; r < 4; ++r) {
          diag[i](r, r) += a2 * g2[r];
          diag[j](r, r) += a2 * g2[r];
          trip.emplace_back(4 * i + r, 4 * j + r, -a2 * g2[r]);
          trip.emplace_back(4 * j + r, 4 * i + r, -a2 * g2[r]);
        }
      }
      auto data = [&](int i, double wt, const Vec3& u) {
        diag[i] += wt * x[i].transpose() * x[i];
        rhs.block<4, 3>(4 * i, 0) += wt * x[i].transpose() * local(u).transpose();
      };
      for (int i = 0; i < n; ++i)
        if (w[i] > 0) data(i, w[i], out.match[i].point);
      for (const LandmarkPair& l : landmarks) data(l.source, opt.landmark_weight * opt.landmark_weight, l.target);
      for (int i = 0; i < n; ++i)
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) trip.emplace_back(4 * i + r, 4 * i + c, diag[i](r, c));
      Eigen::SparseMatrix<double> H(4 * n, 4 * n);
      H.setFromTriplets(trip.begin(), trip.end());
      if (!analysed) {
        solver.analyzePattern(H);
        analysed = true;
      }
      solver.factorize(H);
      if (solver.info() != Eigen::Success) return fail("non-rigid ICP: the normal equations are singular");
      Eigen::MatrixXd next = solver.solve(rhs);
      const double step = (next - X).norm() / std::sqrt(static_cast<double>(n));
      X = std::move(next);
      for (int i = 0; i < n; ++i) out.V[i] = centre + kUnit * (x[i] * X.block<4, 3>(4 * i, 0)).transpose();
      if (step < 1e-4) break;
    }
  }
  // The matches of the final surface.
  for (int i = 0; i < n; ++i) out.match[i] = bvh.closest(out.V[i]);
  return out;
}

}  // namespace facesculpt
