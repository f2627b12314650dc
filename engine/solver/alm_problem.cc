#include "solver/alm_problem.h"

#include <cmath>

#include "solver/bone_frame.h"

namespace facesculpt {
namespace {

Eigen::Matrix3d skew(const Vec3& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

}  // namespace

AlmProblem::AlmProblem(const Model& model, const BoneState& bones, const ConstraintSet& constraints)
    : model_(model), constraints_(constraints) {
  owners_.resize(model.mean_face.size());
  for (size_t k = 0; k < model.patches.size(); ++k)
    for (size_t i = 0; i < model.patches[k].vertices.size(); ++i)
      owners_[model.patches[k].vertices[i]].push_back({static_cast<int>(k), static_cast<int>(i)});
  // The anatomical targets follow the current bone: the sample's triangle and barycentric
  // weights on the edited, posed bone, and the bone-to-skin direction in that triangle's frame.
  for (const AnatomicalSample& a : model.samples) {
    const BoneModel& b = a.bone == 0 ? model.skull : model.jaw;
    const std::vector<Vec3>& V = a.bone == 0 ? bones.skull : bones.jaw;
    const Triangle& t = b.triangles[a.triangle];
    bone_point_.push_back(a.barycentric[0] * V[t.a] + a.barycentric[1] * V[t.b] + a.barycentric[2] * V[t.c]);
    bone_normal_.push_back(frame_direction(V[t.a], V[t.b], V[t.c], a.normal, a.frame));
  }
  const EnergyWeights& w = constraints.weights;
  for (const Patch& p : model.patches)
    for (int k = 0; k < model.modes; ++k)
      tikhonov_.push_back(p.variance[k] > 0 ? std::sqrt(w.tikhonov / p.variance[k]) : std::sqrt(w.tikhonov));
  // Residual rows, for reporting.
  int rows = 0;
  for (const auto& c : constraints.positions) rows += 3 * static_cast<int>(owners_[c.vertex].size());
  for (const auto& c : constraints.projections) rows += 2 * static_cast<int>(owners_[c.vertex].size());
  if (w.overlap > 0)
    for (const auto& o : owners_) rows += 3 * static_cast<int>(o.size() * (o.size() - 1) / 2);
  if (w.anatomy > 0) rows += 3 * static_cast<int>(model.samples.size());
  if (w.tikhonov > 0) rows += model.modes * static_cast<int>(model.patches.size());
  residual_count_ = rows;
}

void AlmProblem::for_each_residual(const std::vector<PatchParams>& P, const Visit& visit, bool jac) const {
  const int n = block_size(), M = model_.modes;
  const EnergyWeights& w = constraints_.weights;
  // Prediction of vertex `local` of patch k and, if asked, its 3 x n Jacobian.
  auto predict = [&](int k, int local, Eigen::MatrixXd* J) {
    const Patch& p = model_.patches[k];
    const PatchParams& q = P[k];
    Vec3 u = p.mean.row(local).transpose() + p.modes.middleRows(3 * local, 3) * q.alpha;
    Vec3 ru = q.R * u;
    if (J) {
      J->resize(3, n);
      J->leftCols<3>() = -skew(ru);  // d(exp([d]x) R u)/dd = -[R u]x
      J->middleCols<3>(3).setIdentity();
      J->rightCols(M) = q.R * p.modes.middleRows(3 * local, 3);
    }
    return Vec3(ru + q.t);
  };
  Eigen::MatrixXd Ja, Jb, empty;
  Eigen::VectorXd r;
  if (w.position > 0)
    for (const PositionTarget& c : constraints_.positions) {
      const double s = std::sqrt(w.position * c.weight);
      for (auto [k, local] : owners_[c.vertex]) {
        Vec3 x = predict(k, local, jac ? &Ja : nullptr);
        r = s * (x - c.target);
        if (jac) Ja *= s;
        visit(r, k, Ja, -1, empty);
      }
    }
  if (w.projection > 0)
    for (const ProjectionTarget& c : constraints_.projections) {
      const double s = std::sqrt(w.projection * c.weight);
      for (auto [k, local] : owners_[c.vertex]) {
        Vec3 x = predict(k, local, jac ? &Ja : nullptr);
        Eigen::Vector4d h = constraints_.view_projection * x.homogeneous();
        Eigen::Vector2d proj = h.head<2>() / h.w();
        r = s * (proj - c.target);
        if (jac) {
          // d(h_xy / h_w)/dx = (A_xy - proj * A_w) / h_w with A the top 3 columns of VP.
          Eigen::Matrix<double, 2, 3> dp;
          const Eigen::Matrix4d& A = constraints_.view_projection;
          for (int row = 0; row < 2; ++row)
            for (int col = 0; col < 3; ++col) dp(row, col) = (A(row, col) - proj[row] * A(3, col)) / h.w();
          Ja = s * dp * Ja;
        }
        visit(r, k, Ja, -1, empty);
      }
    }
  if (w.overlap > 0) {
    const double s = std::sqrt(w.overlap);
    for (size_t v = 0; v < owners_.size(); ++v) {
      const auto& o = owners_[v];
      for (size_t i = 0; i < o.size(); ++i)
        for (size_t j = i + 1; j < o.size(); ++j) {
          Vec3 xa = predict(o[i].first, o[i].second, jac ? &Ja : nullptr);
          Vec3 xb = predict(o[j].first, o[j].second, jac ? &Jb : nullptr);
          r = s * (xa - xb);
          if (jac) {
            Ja *= s;
            Jb *= -s;
          }
          visit(r, o[i].first, Ja, o[j].first, Jb);
        }
    }
  }
  if (w.anatomy > 0) {
    const double s = std::sqrt(w.anatomy);
    for (size_t j = 0; j < model_.samples.size(); ++j) {
      const AnatomicalSample& a = model_.samples[j];
      Vec3 x = predict(a.patch, a.local, jac ? &Ja : nullptr);
      const Eigen::VectorXd& al = P[a.patch].alpha;
      const double d = a.thickness + a.d_thickness.dot(al);
      const Vec3 b = bone_point_[j] + a.d_point * al, nn = bone_normal_[j] + a.d_normal * al;
      r = s * (x - b - d * nn);
      if (jac) {
        Ja.rightCols(M) -= a.d_point + nn * a.d_thickness.transpose() + d * a.d_normal;
        Ja *= s;
      }
      visit(r, a.patch, Ja, -1, empty);
    }
  }
  if (w.tikhonov > 0)
    for (int k = 0; k < patches(); ++k) {
      r.resize(M);
      for (int m = 0; m < M; ++m) r[m] = tikhonov_[k * M + m] * P[k].alpha[m];
      if (jac) {
        Ja = Eigen::MatrixXd::Zero(M, n);
        for (int m = 0; m < M; ++m) Ja(m, 6 + m) = tikhonov_[k * M + m];
      }
      visit(r, k, Ja, -1, empty);
    }
}

double AlmProblem::energy(const std::vector<PatchParams>& params) const {
  double e = 0;
  for_each_residual(
      params, [&](const Eigen::VectorXd& r, int, const Eigen::MatrixXd&, int, const Eigen::MatrixXd&) { e += r.squaredNorm(); },
      false);
  return e;
}

void AlmProblem::apply_update(const Eigen::VectorXd& dx, int n, std::vector<PatchParams>* params) {
  for (size_t k = 0; k < params->size(); ++k) {
    PatchParams& p = (*params)[k];
    const Eigen::Ref<const Eigen::VectorXd> d = dx.segment(k * n, n);
    const Vec3 theta = d.head<3>();
    const double angle = theta.norm();
    if (angle > 0) p.R = Eigen::AngleAxisd(angle, theta / angle).toRotationMatrix() * p.R;
    p.t += d.segment<3>(3);
    p.alpha += d.tail(n - 6);
  }
}

Eigen::VectorXd AlmProblem::residual_vector(const std::vector<PatchParams>& params) const {
  std::vector<double> r;
  for_each_residual(
      params,
      [&](const Eigen::VectorXd& v, int, const Eigen::MatrixXd&, int, const Eigen::MatrixXd&) {
        r.insert(r.end(), v.data(), v.data() + v.size());
      },
      false);
  return Eigen::Map<Eigen::VectorXd>(r.data(), r.size());
}

Eigen::MatrixXd AlmProblem::dense_jacobian(const std::vector<PatchParams>& params) const {
  const int n = block_size();
  std::vector<Eigen::MatrixXd> rows;
  int total = 0;
  for_each_residual(params, [&](const Eigen::VectorXd& r, int a, const Eigen::MatrixXd& Ja, int b,
                                const Eigen::MatrixXd& Jb) {
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(r.size(), patches() * n);
    J.middleCols(a * n, n) = Ja;
    if (b >= 0) J.middleCols(b * n, n) += Jb;
    total += static_cast<int>(r.size());
    rows.push_back(std::move(J));
  });
  Eigen::MatrixXd J(total, patches() * n);
  int at = 0;
  for (const auto& R : rows) {
    J.middleRows(at, R.rows()) = R;
    at += static_cast<int>(R.rows());
  }
  return J;
}

}  // namespace facesculpt
