// Least-squares rigid alignment (Kabsch): the rotation and translation that best map one
// point set onto another with the same ordering.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "mesh.h"

namespace facesculpt {

// P, Q  #P points each; returns R, t with R * p + t ~ q (no reflection).
void rigid_align(const std::vector<Vec3>& P, const std::vector<Vec3>& Q, Eigen::Matrix3d* R, Vec3* t);

}  // namespace facesculpt
