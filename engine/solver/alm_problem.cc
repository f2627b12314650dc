#include "solver/alm_problem.h"

#include <cmath>
#include <limits>

namespace facesculpt {
namespace {

Eigen::Matrix3d skew(const Vec3& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

}  // namespace

AlmProblem::AlmProblem(const Model& model, const BoneState& bones, const ConstraintSet& constraints, Overlap overlap)
    : model_(model), constraints_(constraints) {
  const size_t V = model.mean_face.size();
  owner_offset_.assign(V + 1, 0);
  for (const Patch& p : model.patches)
    for (int v : p.vertices) ++owner_offset_[v + 1];
  for (size_t v = 0; v < V; ++v) owner_offset_[v + 1] += owner_offset_[v];
  owners_.resize(owner_offset_[V]);
  std::vector<int> fill(owner_offset_.begin(), owner_offset_.end() - 1);
  for (size_t k = 0; k < model.patches.size(); ++k)
    for (size_t i = 0; i < model.patches[k].vertices.size(); ++i)
      owners_[fill[model.patches[k].vertices[i]]++] = {static_cast<int>(k), static_cast<int>(i)};
  auto owners_of = [&](int v) {
    return std::make_pair(owners_.begin() + owner_offset_[v], owners_.begin() + owner_offset_[v + 1]);
  };
  // The anatomical targets follow the current bone: the sample's triangle and barycentric
  // weights on the edited, posed bone, and the bone-to-skin direction in that triangle's frame.
  samples_on_bones(model, bones, &bone_point_, &bone_normal_);
  if (bone_count() > 0) {
    bone_point0_ = bone_point_;
    bone_normal0_ = bone_normal_;
    bone_c_ = constraints.bones.c0;
    anchors_.H = Eigen::MatrixXd::Zero(bone_count(), bone_count());  // none until anchor_released
    anchors_.g = Eigen::VectorXd::Zero(bone_count());
  }
  const EnergyWeights& w = constraints.weights;
  for (const Patch& p : model.patches)
    for (int k = 0; k < model.modes; ++k)
      tikhonov_.push_back(p.variance[k] > 0 ? std::sqrt(w.tikhonov / p.variance[k]) : std::sqrt(w.tikhonov));
  if (w.position > 0)
    for (size_t c = 0; c < constraints.positions.size(); ++c)
      for (auto [o, end] = owners_of(constraints.positions[c].vertex); o != end; ++o)
        terms_.push_back({Term::kPosition, o->first, o->second, -1, -1, static_cast<int>(c)});
  if (w.projection > 0)
    for (size_t c = 0; c < constraints.projections.size(); ++c)
      for (auto [o, end] = owners_of(constraints.projections[c].vertex); o != end; ++o)
        terms_.push_back({Term::kProjection, o->first, o->second, -1, -1, static_cast<int>(c)});
  if (w.overlap > 0 && overlap == Overlap::kPairs)
    for (size_t v = 0; v < V; ++v)
      for (int i = owner_offset_[v]; i < owner_offset_[v + 1]; ++i)
        for (int j = i + 1; j < owner_offset_[v + 1]; ++j)
          terms_.push_back(
              {Term::kOverlap, owners_[i].first, owners_[i].second, owners_[j].first, owners_[j].second, -1});
  if (w.anatomy > 0)
    for (size_t j = 0; j < model.samples.size(); ++j)
      if (constraints.anatomy_scale.empty() || constraints.anatomy_scale[j] > 0)
        terms_.push_back({Term::kAnatomy, model.samples[j].patch, model.samples[j].local, -1, -1, static_cast<int>(j)});
  if (w.tikhonov > 0)
    for (int k = 0; k < patches(); ++k) terms_.push_back({Term::kTikhonov, k, -1, -1, -1, k});
  int rows = 0;
  for (const Term& t : terms_) rows += term_rows(t);
  residual_count_ = rows;
}

int AlmProblem::term_rows(const Term& t) const {
  switch (t.kind) {
    case Term::kProjection: return 2;
    case Term::kTikhonov: return model_.modes;
    default: return 3;
  }
}

void AlmProblem::evaluate(const Term& term, const PatchParams& pa, const PatchParams* pb, Eigen::VectorXd* r,
                          Eigen::MatrixXd* Ja, Eigen::MatrixXd* Jb, Vec3* ua, Vec3* ub) const {
  const int n = block_size(), M = model_.modes;
  const EnergyWeights& w = constraints_.weights;
  // Prediction of vertex `local` of patch k with parameters q and, if asked, its 3 x n Jacobian:
  // x = R u + t, u = U + D alpha; d/d theta = -[R u]x, d/dt = I, d/d alpha = R D.
  auto predict = [&](int k, int local, const PatchParams& q, Eigen::MatrixXd* J, Vec3* u_out) {
    const Patch& p = model_.patches[k];
    Vec3 u = p.mean.row(local).transpose() + p.modes.middleRows(3 * local, 3) * q.alpha;
    if (u_out) *u_out = u;
    Vec3 ru = q.R * u;
    if (J) {
      J->resize(3, n);
      J->leftCols<3>() = -skew(ru);
      J->middleCols<3>(3).setIdentity();
      J->rightCols(M) = q.R * p.modes.middleRows(3 * local, 3);
    }
    return Vec3(ru + q.t);
  };
  switch (term.kind) {
    case Term::kPosition: {
      const PositionTarget& c = constraints_.positions[term.index];
      const double s = std::sqrt(w.position * c.weight);
      Vec3 x = predict(term.a, term.local_a, pa, Ja, ua);
      *r = s * (x - c.target);
      if (Ja) *Ja *= s;
      break;
    }
    case Term::kProjection: {
      const ProjectionTarget& c = constraints_.projections[term.index];
      const double s = std::sqrt(w.projection * c.weight);
      Vec3 x = predict(term.a, term.local_a, pa, Ja, ua);
      if (c.mirrored) {  // proj(M x), M = diag(-1, 1, 1): dx' = M dx
        x.x() = -x.x();
        if (Ja) Ja->row(0) *= -1;
      }
      Eigen::Vector4d h = constraints_.view_projection * x.homogeneous();
      if (!(h.w() > 0)) {
        // At or behind the camera the projection has no meaning: an infinite energy, so no
        // step is accepted into that side and a solve starting there is refused.
        *r = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
        if (Ja) Ja->setZero(2, n);
        break;
      }
      Eigen::Vector2d proj = h.head<2>() / h.w();
      *r = s * (proj - c.target);
      if (Ja) {
        // d(h_xy / h_w)/dx = (A_xy - proj * A_w) / h_w with A the top 3 columns of VP.
        Eigen::Matrix<double, 2, 3> dp;
        const Eigen::Matrix4d& A = constraints_.view_projection;
        for (int row = 0; row < 2; ++row)
          for (int col = 0; col < 3; ++col) dp(row, col) = (A(row, col) - proj[row] * A(3, col)) / h.w();
        *Ja = s * dp * *Ja;
      }
      break;
    }
    case Term::kOverlap: {
      const double s = std::sqrt(w.overlap);
      Vec3 xa = predict(term.a, term.local_a, pa, Ja, ua);
      Vec3 xb = predict(term.b, term.local_b, *pb, Jb, ub);
      *r = s * (xa - xb);
      if (Ja) *Ja *= s;
      if (Jb) *Jb *= -s;
      break;
    }
    case Term::kAnatomy: {
      const AnatomicalSample& a = model_.samples[term.index];
      const double s = anatomy_sqrt_weight(term.index);
      const Vec3 x = predict(term.a, term.local_a, pa, Ja, ua);
      *r = s * anatomy_residual(a, x, bone_point_[term.index], bone_normal_[term.index], pa.alpha);
      if (Ja) {  // d r / d alpha = -(B + (n + N alpha) d_thickness^T + d(alpha) N), with R D from predict
        const Eigen::VectorXd& al = pa.alpha;
        const double d = a.thickness + a.d_thickness.dot(al);
        const Vec3 nn = bone_normal_[term.index] + a.d_normal * al;
        Ja->rightCols(M) -= a.d_point + nn * a.d_thickness.transpose() + d * a.d_normal;
        *Ja *= s;
      }
      break;
    }
    case Term::kTikhonov: {
      r->resize(M);
      for (int m = 0; m < M; ++m) (*r)[m] = tikhonov_[term.a * M + m] * pa.alpha[m];
      if (Ja) {
        *Ja = Eigen::MatrixXd::Zero(M, n);
        for (int m = 0; m < M; ++m) (*Ja)(m, 6 + m) = tikhonov_[term.a * M + m];
      }
      break;
    }
  }
}

void AlmProblem::for_each_residual(const std::vector<PatchParams>& P, const Visit& visit, bool jac) const {
  Eigen::MatrixXd Ja, Jb, empty;
  Eigen::VectorXd r;
  for (const Term& t : terms_) {
    const PatchParams* pb = t.b >= 0 ? &P[t.b] : nullptr;
    evaluate(t, P[t.a], pb, &r, jac ? &Ja : nullptr, jac && pb ? &Jb : nullptr);
    visit(r, t.a, Ja, t.b, pb ? Jb : empty);
  }
}

double AlmProblem::energy(const std::vector<PatchParams>& params) const {
  double e = bone_energy();
  for_each_residual(
      params,
      [&](const Eigen::VectorXd& r, int, const Eigen::MatrixXd&, int, const Eigen::MatrixXd&) { e += r.squaredNorm(); },
      false);
  return e;
}

void AlmProblem::set_bone_coefficients(const Eigen::VectorXd& c) {
  const BoneUnknowns& u = constraints_.bones;
  const Eigen::VectorXd dc = c - u.c0;
  for (size_t j = 0; j < bone_point_.size(); ++j) {
    bone_point_[j] = bone_point0_[j] + u.point.middleRows<3>(3 * j) * dc;
    bone_normal_[j] = bone_normal0_[j] + u.normal.middleRows<3>(3 * j) * dc;
  }
  bone_c_ = c;
}

double AlmProblem::anatomy_sqrt_weight(int j) const {
  const double scale = constraints_.anatomy_scale.empty() ? 1.0 : constraints_.anatomy_scale[j];
  return std::sqrt(constraints_.weights.anatomy * scale * model_.samples[j].weight);
}

void AlmProblem::bone_jacobian(const Term& t, const PatchParams& pa, Eigen::MatrixXd* Jc) const {
  const AnatomicalSample& a = model_.samples[t.index];
  const double s = anatomy_sqrt_weight(t.index);
  const double d = a.thickness + a.d_thickness.dot(pa.alpha);
  const BoneUnknowns& u = constraints_.bones;
  *Jc = -s * (u.point.middleRows(3 * t.index, 3) + d * u.normal.middleRows(3 * t.index, 3));
}

ReleasedAnchors released_anchors(const Model& model, const ConstraintSet& c, const std::vector<Vec3>& points,
                                 const std::vector<Vec3>& normals, const std::vector<PatchParams>& start) {
  const BoneUnknowns& u = c.bones;
  ReleasedAnchors out;
  out.H = Eigen::MatrixXd::Zero(u.count(), u.count());
  out.g = Eigen::VectorXd::Zero(u.count());
  const double w = c.weights.anatomy;
  if (u.count() == 0 || !(w > 0) || c.anatomy_scale.empty()) return out;
  for (size_t j = 0; j < model.samples.size(); ++j) {
    const double released = 1 - c.anatomy_scale[j];
    if (!(released > 0)) continue;
    const AnatomicalSample& a = model.samples[j];
    const PatchParams& q = start[a.patch];
    const Vec3 x = patch_prediction(model.patches[a.patch], a.local, q);
    // At c0: the bones' side of r = x - b(c) - B alpha - d (n(c) + N alpha) about it.
    const double s = std::sqrt(w * released * a.weight), d0 = a.thickness + a.d_thickness.dot(q.alpha);
    const Vec3 r0 = s * anatomy_residual(a, x, points[j], normals[j], q.alpha);
    const Eigen::MatrixXd J = -s * (u.point.middleRows<3>(3 * j) + d0 * u.normal.middleRows<3>(3 * j));  // 3 x C
    out.H.noalias() += J.transpose() * J;
    out.g.noalias() += J.transpose() * r0;
    out.k0 += r0.squaredNorm();
  }
  return out;
}

void AlmProblem::anchor_released(const std::vector<PatchParams>& start) {
  anchors_ = released_anchors(model_, constraints_, bone_point0_, bone_normal0_, start);
}

double AlmProblem::bone_energy() const {
  if (bone_count() == 0) return 0;
  const BoneUnknowns& u = constraints_.bones;
  const Eigen::VectorXd dc = bone_c_ - u.c0;
  // prior |c|^2 + k0 + 2 g . dc + dc^T H dc
  return u.prior * bone_c_.squaredNorm() + anchors_.k0 + dc.dot(2 * anchors_.g + anchors_.H * dc);
}

void AlmProblem::add_bone_terms(Eigen::MatrixXd* Hcc, Eigen::VectorXd* gc) const {
  const BoneUnknowns& u = constraints_.bones;
  const Eigen::VectorXd dc = bone_c_ - u.c0;
  // prior |c|^2 as the residual sqrt(prior) c: J^T J = prior I, J^T r = prior c
  Hcc->diagonal().array() += u.prior;
  *gc += u.prior * bone_c_;
  *Hcc += anchors_.H;
  gc->noalias() += anchors_.g + anchors_.H * dc;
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
  for_each_residual(params,
                    [&](const Eigen::VectorXd& r, int a, const Eigen::MatrixXd& Ja, int b, const Eigen::MatrixXd& Jb) {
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
