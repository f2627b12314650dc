#include "rigid_align.h"

namespace facesculpt {

void rigid_align(const std::vector<Vec3>& P, const std::vector<Vec3>& Q, Eigen::Matrix3d* R, Vec3* t) {
  Vec3 cp = Vec3::Zero(), cq = Vec3::Zero();
  for (size_t i = 0; i < P.size(); ++i) {
    cp += P[i];
    cq += Q[i];
  }
  cp /= P.size();
  cq /= Q.size();
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < P.size(); ++i) H += (P[i] - cp) * (Q[i] - cq).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  *R = svd.matrixV() * D * svd.matrixU().transpose();
  *t = cq - *R * cp;
}

}  // namespace facesculpt
