#include "model/pca.h"

namespace facesculpt {

Pca pca(const Eigen::MatrixXd& X, int max_modes, const Eigen::VectorXd* center) {
  Pca p;
  const Eigen::Index S = X.cols();
  p.mean = center ? *center : Eigen::VectorXd(X.rowwise().mean());
  Eigen::MatrixXd C = X.colwise() - p.mean;
  // G = C^T C; if G v = l v then C v / sqrt(l) is a unit mode with variance l / (S - 1).
  Eigen::MatrixXd G = C.transpose() * C;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(G);
  const double denom = std::max<Eigen::Index>(S - 1, 1);
  p.total_variance = std::max(0.0, eig.eigenvalues().sum()) / denom;
  int m = 0;
  for (Eigen::Index k = S - 1; k >= 0 && m < max_modes; --k)
    if (eig.eigenvalues()[k] > 1e-9 * std::max(1.0, eig.eigenvalues()[S - 1])) ++m;
  p.modes.resize(X.rows(), m);
  p.variance.resize(m);
  for (int j = 0; j < m; ++j) {
    Eigen::Index k = S - 1 - j;
    double l = eig.eigenvalues()[k];
    p.modes.col(j) = C * eig.eigenvectors().col(k) / std::sqrt(l);
    p.variance[j] = l / denom;
  }
  return p;
}

Eigen::VectorXd project(const Pca& p, const Eigen::VectorXd& x) { return p.modes.transpose() * (x - p.mean); }

}  // namespace facesculpt
