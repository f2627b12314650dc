// Principal component analysis of a few high-dimensional samples (columns), through the
// S x S Gram matrix so that the cost grows with the dimension only linearly.
#pragma once

#include <Eigen/Dense>

namespace facesculpt {

struct Pca {
  Eigen::VectorXd mean;       // d
  Eigen::MatrixXd modes;      // d x m, orthonormal columns
  Eigen::VectorXd variance;   // m, per mode (sample variance, divided by S - 1)
  double total_variance = 0;  // sum over all modes
};

// X  d x S samples as columns; keeps at most `max_modes` modes (fewer if the data has fewer).
// With `center`, the modes describe the spread about that point instead of the sample mean
// (and `mean` is set to it).
Pca pca(const Eigen::MatrixXd& X, int max_modes, const Eigen::VectorXd* center = nullptr);

// Coefficients of x in the PCA basis: modes^T (x - mean).
Eigen::VectorXd project(const Pca& p, const Eigen::VectorXd& x);

}  // namespace facesculpt
