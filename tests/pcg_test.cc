// The CPU reference's preconditioned CG on block-sparse normal equations, against a dense
// solve of the same damped system: at the paper's block size (11, the compiled-in path) and at
// another (the general path), with and without the bones' border and corner.
#include <gtest/gtest.h>

#include <random>

#include "solver/gauss_newton.h"

namespace facesculpt {
namespace {

// H = J^T J of a random J whose rows each touch one patch or a pair of neighbouring patches on
// a ring of K patches (and, with C > 0, the C bone columns), as a BlockSparseMatrix and dense.
struct System {
  BlockSparseMatrix A;
  Eigen::MatrixXd dense;  // K n + C square
};

System random_system(int K, int n, int C, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  const int kn = K * n;
  std::vector<Eigen::MatrixXd> rows;
  for (int a = 0; a < K; ++a)
    for (int b : {a, (a + 1) % K, (a + 3) % K}) {
      // Every row has a part on patch a and, unless b == a, one on patch b; a third of them
      // also reach the bones.
      Eigen::MatrixXd J = Eigen::MatrixXd::Zero(4, kn + C);
      for (int r = 0; r < 4; ++r) {
        for (int l = 0; l < n; ++l) J(r, a * n + l) = normal(rng);
        if (b != a)
          for (int l = 0; l < n; ++l) J(r, b * n + l) = normal(rng);
        if (C > 0 && b == a && a % 3 == 0)
          for (int l = 0; l < C; ++l) J(r, kn + l) = normal(rng);
      }
      rows.push_back(J);
    }
  Eigen::MatrixXd stacked(4 * int(rows.size()), kn + C);
  for (size_t i = 0; i < rows.size(); ++i) stacked.middleRows(4 * i, 4) = rows[i];
  System s;
  s.dense = stacked.transpose() * stacked;
  s.A.n = n;
  s.A.cols.resize(K);
  s.A.blocks.resize(K);
  for (int i = 0; i < K; ++i) {
    s.A.cols[i] = {i, (i + 1) % K, (i + 3) % K, (i + K - 1) % K, (i + K - 3) % K};
    std::sort(s.A.cols[i].begin(), s.A.cols[i].end());
    for (int j : s.A.cols[i]) s.A.blocks[i].push_back(s.dense.block(i * n, j * n, n, n));
  }
  if (C > 0) {
    s.A.border = s.dense.topRightCorner(kn, C);
    s.A.corner = s.dense.bottomRightCorner(C, C);
  }
  return s;
}

// The relative error of pcg's solution of (A + mu diag(A)) x = b against a dense LDLT solve.
double relative_error(int K, int n, int C, double mu, int* iterations) {
  const System s = random_system(K, n, C, 17u + unsigned(n) + 100u * unsigned(C));
  Eigen::MatrixXd damped = s.dense;
  damped.diagonal() += mu * s.dense.diagonal().cwiseMax(1e-9);
  std::mt19937 rng(5);
  std::normal_distribution<double> normal;
  Eigen::VectorXd b(s.dense.rows());
  for (Eigen::Index i = 0; i < b.size(); ++i) b(i) = normal(rng);
  const Eigen::VectorXd expected = damped.ldlt().solve(b);
  Eigen::VectorXd x;
  *iterations = pcg(s.A, mu, b, &x, 2000, 1e-13);
  return (x - expected).norm() / expected.norm();
}

TEST(PcgTest, SolvesTheDampedSystemAtThePapersBlockSize) {
  int iterations = 0;
  EXPECT_LT(relative_error(24, 11, 0, 1e-4, &iterations), 1e-9);
  EXPECT_GT(iterations, 5);  // a real iteration, not a preconditioner that is the inverse
  EXPECT_LT(relative_error(24, 11, 0, 0.5, &iterations), 1e-9);
}

TEST(PcgTest, SolvesTheDampedSystemAtAnyBlockSize) {
  int iterations = 0;
  EXPECT_LT(relative_error(24, 9, 0, 1e-4, &iterations), 1e-9);
  EXPECT_GT(iterations, 5);
  EXPECT_LT(relative_error(13, 14, 0, 1e-2, &iterations), 1e-9);
}

TEST(PcgTest, SolvesTheDampedSystemWithTheBonesBorder) {
  int iterations = 0;
  EXPECT_LT(relative_error(24, 11, 7, 1e-4, &iterations), 1e-9);
  EXPECT_GT(iterations, 5);
  EXPECT_LT(relative_error(24, 9, 7, 1e-4, &iterations), 1e-9);
}

}  // namespace
}  // namespace facesculpt
