#include "solver/overlap_moments.h"

#include "parallel_for.h"

namespace facesculpt {
namespace {

// w^0 .. w^M of patch k's vertex `local`, stacked (3 L).
void stacked(const Patch& P, int local, Eigen::VectorXd* w) {
  const int M = int(P.modes.cols());
  w->resize(3 * (M + 1));
  w->head<3>() = P.mean.row(local).transpose();
  for (int m = 0; m < M; ++m) w->segment<3>(3 * (m + 1)) = P.modes.block<3, 1>(3 * local, m);
}

Vec3 axial(const Eigen::Matrix3d& Z) { return Vec3(Z(2, 1) - Z(1, 2), Z(0, 2) - Z(2, 0), Z(1, 0) - Z(0, 1)); }

}  // namespace

OverlapMoments overlap_moments(const Model& model, const OverlapTopology& T, int threads) {
  const int K = int(model.patches.size()), P = int(T.pairs.size()), L = model.modes + 1;
  OverlapMoments out;
  out.L = L;
  out.X.assign(size_t(K + P) * L * L, Eigen::Matrix3d::Zero());
  out.ga.assign(size_t(K + P) * L, Vec3::Zero());
  out.gb.assign(size_t(K + P) * L, Vec3::Zero());
  out.n.assign(K + P, 0.0);
  auto local = [&](int e) { return e - T.entry_offset[T.entry_patch[e]]; };
  parallel_for(K + P, threads, [&](int r) {
    Eigen::MatrixXd X = Eigen::MatrixXd::Zero(3 * L, 3 * L);  // sum s wb wa^T
    Eigen::VectorXd wa, wb, sa = Eigen::VectorXd::Zero(3 * L), sb = Eigen::VectorXd::Zero(3 * L);
    double n = 0;
    auto add = [&](int ea, int eb, double s) {
      stacked(model.patches[T.entry_patch[ea]], local(ea), &wa);
      stacked(model.patches[T.entry_patch[eb]], local(eb), &wb);
      X.noalias() += (s * wb) * wa.transpose();
      sa += s * wa;
      sb += s * wb;
      n += s;
    };
    if (r < K) {
      for (int e = T.entry_offset[r]; e < T.entry_offset[r + 1]; ++e)
        if (T.entry_owners[e] >= 2) add(e, e, double(T.entry_owners[e] - 1));
    } else {
      const int p = r - K;
      for (int s = T.pair_offset[p]; s < T.pair_offset[p + 1]; ++s) add(T.shared[s][0], T.shared[s][1], 1.0);
    }
    for (int i = 0; i < L; ++i) {
      for (int j = 0; j < L; ++j) out.X[size_t(r) * L * L + i * L + j] = X.block<3, 3>(3 * i, 3 * j);
      out.ga[size_t(r) * L + i] = sa.segment<3>(3 * i);
      out.gb[size_t(r) * L + i] = sb.segment<3>(3 * i);
    }
    out.n[r] = n;
  });
  return out;
}

void add_overlap_block(const OverlapMoments& mo, int r, const PatchParams& a, const PatchParams& b, double scale,
                       Eigen::MatrixXd* H) {
  const int L = mo.L;
  auto beta = [](const PatchParams& q, int i) { return i == 0 ? 1.0 : q.alpha[i - 1]; };
  const Eigen::Matrix3d RaT = a.R.transpose();
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  auto& h = *H;
  for (int i = 0; i < L; ++i) {  // b's shape vector
    const double bi = beta(b, i);
    for (int j = 0; j < L; ++j) {  // a's
      const double aj = beta(a, j);
      const Eigen::Matrix3d B =
          b.R * mo.X[size_t(r) * L * L + i * L + j] * RaT;  // sum q p^T, q = R_b w_b^i, p = R_a w_a^j
      S += (bi * aj) * B;
      const Vec3 ax = axial(B);                                             // sum p x q
      if (i > 0) h.block<3, 1>(0, 5 + i) += (scale * aj) * ax;              // a's rotation, b's mode i - 1
      if (j > 0) h.block<1, 3>(5 + j, 0) -= (scale * bi) * ax.transpose();  // a's mode j - 1, b's rotation
      if (i > 0 && j > 0) h(5 + j, 5 + i) += scale * B.trace();             // mode-mode
    }
  }
  Vec3 ua = Vec3::Zero(), ub = Vec3::Zero();
  for (int i = 0; i < L; ++i) {
    const Vec3& ga = mo.ga[size_t(r) * L + i];
    const Vec3& gb = mo.gb[size_t(r) * L + i];
    ua += beta(a, i) * ga;
    ub += beta(b, i) * gb;
    if (i > 0) {
      h.block<3, 1>(3, 5 + i) += scale * (b.R * gb);              // a's translation, b's mode
      h.block<1, 3>(5 + i, 3) += scale * (a.R * ga).transpose();  // a's mode, b's translation
    }
  }
  const Vec3 Ya = a.R * ua, Yb = b.R * ub;
  h.block<3, 3>(0, 0) += scale * (S.trace() * Eigen::Matrix3d::Identity() - S);
  for (int c = 0; c < 3; ++c) {
    const Vec3 ra = Vec3::Unit(c).cross(Ya), rb = Vec3::Unit(c).cross(Yb);
    h.block<1, 3>(c, 3) += scale * ra.transpose();  // a's rotation c, b's translation: [Ya]x row c
    h.block<3, 1>(3, c) += scale * rb;              // a's translation, b's rotation c: -[Yb]x column c
    h(3 + c, 3 + c) += scale * mo.n[r];
  }
}

}  // namespace facesculpt
