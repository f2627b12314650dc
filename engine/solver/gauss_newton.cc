#include "solver/gauss_newton.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "solver/alm_assembly.h"
#include "solver/alm_problem.h"
#include "solver/overlap_moments.h"

namespace facesculpt {

Eigen::MatrixXd& BlockSparseMatrix::at(int i, int j) {
  auto it = std::lower_bound(cols[i].begin(), cols[i].end(), j);
  return blocks[i][it - cols[i].begin()];
}

namespace {

// The damped system A + D (D = mu diag(A), floored) packed for the CG's products, with its
// preconditioner. A is symmetric, so only its upper blocks are kept, row by row in one array
// (each n x n, column-major; a row's first block is its diagonal one, D folded in), and the
// lower ones are applied as their transposes: half the bytes a product streams. Minv holds the
// inverse damped diagonal blocks, so that preconditioning is a product too, not two triangular
// solves. N is n where it is fixed at compile time (as Ceres specializes its block sizes):
// Eigen then unrolls and vectorizes the 11 x 11 products, which at the dynamic size are loops of
// a few elements each.
template <int N>
class PackedSystem {
 public:
  using Block = Eigen::Matrix<double, N, N>;
  using Segment = Eigen::Matrix<double, N, 1>;

  PackedSystem(const BlockSparseMatrix& A, double mu) : K_(int(A.cols.size())), n_(A.n), nn_(size_t(n_) * n_) {
    first_.assign(K_ + 1, 0);
    minv_.resize(K_ * nn_);
    for (int i = 0; i < K_; ++i) {
      for (size_t k = 0; k < A.cols[i].size(); ++k) {
        const int j = A.cols[i][k];
        if (j < i) continue;
        col_.push_back(j);
        upper_.resize(upper_.size() + nn_);
        Eigen::Map<Block> B(upper_.data() + upper_.size() - nn_, n_, n_);
        B = A.blocks[i][k];
        if (j == i) {
          B.diagonal() += mu * B.diagonal().cwiseMax(1e-9);
          Eigen::Map<Block>(minv_.data() + i * nn_, n_, n_) = B.ldlt().solve(Block::Identity(n_, n_));
        }
      }
      first_[i + 1] = int(col_.size());
    }
  }

  // q = (A + D) p over the patches' rows (the first K n entries of p and q).
  void multiply(const double* p, double* q) const {
    std::fill(q, q + size_t(K_) * n_, 0.0);
    for (int i = 0; i < K_; ++i) {
      const Eigen::Map<const Segment> p_i(p + i * n_, n_);
      Segment q_i = Segment::Zero(n_);
      for (int k = first_[i]; k < first_[i + 1]; ++k) {
        const Eigen::Map<const Block> B(upper_.data() + k * nn_, n_, n_);
        const int j = col_[k];
        q_i.noalias() += B.lazyProduct(Eigen::Map<const Segment>(p + j * n_, n_));  // q_i += A_ij p_j
        if (j != i)
          Eigen::Map<Segment>(q + j * n_, n_).noalias() += B.transpose().lazyProduct(p_i);  // q_j += A_ij^T p_i
      }
      Eigen::Map<Segment>(q + i * n_, n_) += q_i;
    }
  }
  // z_i = (A_ii + D_ii)^-1 r_i for every patch i.
  void precondition(const double* r, double* z) const {
    for (int i = 0; i < K_; ++i)
      Eigen::Map<Segment>(z + i * n_, n_).noalias() = Eigen::Map<const Block>(minv_.data() + i * nn_, n_, n_)
                                                          .lazyProduct(Eigen::Map<const Segment>(r + i * n_, n_));
  }
  // W = (A_ii + D_ii)^-1 B_i block row by block row (B: K n x C).
  Eigen::MatrixXd inverse_diagonal_times(const Eigen::MatrixXd& B) const {
    Eigen::MatrixXd W(B.rows(), B.cols());
    for (int i = 0; i < K_; ++i)
      W.middleRows(i * n_, n_).noalias() =
          Eigen::Map<const Block>(minv_.data() + i * nn_, n_, n_) * B.middleRows(i * n_, n_);
    return W;
  }

 private:
  int K_, n_;
  size_t nn_;
  std::vector<int> first_, col_;  // block row i's blocks: [first_[i], first_[i + 1]), columns col_
  std::vector<double> upper_, minv_;
};

template <int N>
int packed_pcg(const BlockSparseMatrix& A, double mu, const Eigen::VectorXd& b, Eigen::VectorXd* x, double* residual,
               int max_iterations, double tolerance) {
  const PackedSystem<N> M(A, mu);
  const int K = static_cast<int>(A.cols.size()), n = A.n;
  // With the bones as unknowns the preconditioner keeps the border: M = [D B; B^T Hc], D the
  // damped diagonal blocks, solved exactly through its Schur complement S = Hc - B^T D^-1 B
  // (C x C): with W = D^-1 B,
  //   z_c = S^-1 (r_c - W^T r_p),   z_p = D^-1 r_p - W z_c.
  // The bones couple to every patch with samples, so block-Jacobi alone (the corner on its
  // own) took 63 CG iterations per Gauss-Newton step on the default model against 5 with the
  // border kept. Should S not be positive definite (D is not A), the corner alone stands in.
  const Eigen::Index C = A.corner.rows(), kn = Eigen::Index(K) * n;
  Eigen::MatrixXd Hc, W;
  Eigen::LDLT<Eigen::MatrixXd> schur;
  if (C > 0) {
    Hc = A.corner;
    Hc.diagonal() += mu * Hc.diagonal().cwiseMax(1e-9);
    W = M.inverse_diagonal_times(A.border);
    schur.compute(Hc - A.border.transpose() * W);
    if (schur.info() != Eigen::Success || !(schur.vectorD().array() > 0).all()) {
      W.setZero();
      schur.compute(Hc);
    }
  }
  auto apply_A = [&](const Eigen::VectorXd& p, Eigen::VectorXd* q) {
    q->resize(p.size());
    M.multiply(p.data(), q->data());
    if (C == 0) return;
    // [q_p; q_c] += [B p_c; B^T p_p + Hc p_c]
    q->head(kn).noalias() += A.border * p.tail(C);
    q->tail(C).noalias() = A.border.transpose() * p.head(kn) + Hc * p.tail(C);
  };
  auto precondition = [&](const Eigen::VectorXd& r, Eigen::VectorXd* z) {
    z->resize(r.size());
    M.precondition(r.data(), z->data());
    if (C == 0) return;
    z->tail(C) = schur.solve(r.tail(C) - W.transpose() * r.head(kn));
    z->head(kn).noalias() -= W * z->tail(C);
  };
  x->setZero(b.size());
  Eigen::VectorXd r = b, z, p, q;
  precondition(r, &z);
  p = z;
  double rz = r.dot(z);
  const double stop = tolerance * b.norm();
  int it = 0;
  for (; it < max_iterations && r.norm() > stop; ++it) {
    apply_A(p, &q);
    const double alpha = rz / p.dot(q);  // x = x + alpha p, r = r - alpha A p
    *x += alpha * p;
    r -= alpha * q;
    precondition(r, &z);
    const double rz_next = r.dot(z);
    p = z + (rz_next / rz) * p;  // p = z + beta p
    rz = rz_next;
  }
  if (residual) *residual = b.norm() > 0 ? r.norm() / b.norm() : 0.0;
  return it;
}

}  // namespace

int pcg(const BlockSparseMatrix& A, double mu, const Eigen::VectorXd& b, Eigen::VectorXd* x, int max_iterations,
        double tolerance, double* relative_residual) {
  // 11: six rigid unknowns and the five modes of the paper's models.
  if (A.n == 11) return packed_pcg<11>(A, mu, b, x, relative_residual, max_iterations, tolerance);
  return packed_pcg<Eigen::Dynamic>(A, mu, b, x, relative_residual, max_iterations, tolerance);
}

BlockSparseMatrix normal_equations_structure(const Model& model, int n) {
  const int K = static_cast<int>(model.patches.size());
  BlockSparseMatrix H;
  H.n = n;
  H.cols.resize(K);
  for (int i = 0; i < K; ++i) {
    H.cols[i] = model.patches[i].neighbours;
    H.cols[i].push_back(i);
    std::sort(H.cols[i].begin(), H.cols[i].end());
  }
  H.blocks.resize(K);
  for (int i = 0; i < K; ++i) H.blocks[i].assign(H.cols[i].size(), Eigen::MatrixXd::Zero(n, n));
  return H;
}

void assemble_normal_equations(const AlmProblem& problem, const std::vector<PatchParams>& params, BlockSparseMatrix* Hp,
                               Eigen::VectorXd* gp) {
  BlockSparseMatrix& H = *Hp;
  Eigen::VectorXd& g = *gp;
  const int K = problem.patches(), n = problem.block_size();
  for (auto& row : H.blocks)
    for (auto& b : row) b.setZero();
  g = Eigen::VectorXd::Zero(K * n);
  problem.for_each_residual(
      params, [&](const Eigen::VectorXd& r, int a, const Eigen::MatrixXd& Ja, int b, const Eigen::MatrixXd& Jb) {
        // Coefficient-wise (lazy) products: the blocks are tiny (k x 11), and Eigen's general
        // product would allocate and block them like large matrices.
        H.at(a, a) += Ja.transpose().lazyProduct(Ja);
        g.segment(a * n, n) += Ja.transpose().lazyProduct(r);
        if (b >= 0) {
          H.at(b, b) += Jb.transpose().lazyProduct(Jb);
          // Upper triangle only; the lower one is its transpose, filled below.
          if (a < b) H.at(a, b) += Ja.transpose().lazyProduct(Jb);
          else H.at(b, a) += Jb.transpose().lazyProduct(Ja);
          g.segment(b * n, n) += Jb.transpose().lazyProduct(r);
        }
      });
  for (int i = 0; i < K; ++i)
    for (int j : H.cols[i])
      if (j > i) H.at(j, i) = H.at(i, j).transpose();
}

Status validate_levenberg(const LevenbergOptions& lm) {
  // mu must stay positive and finite, and a rejection must damp more than an acceptance
  // undamps, or the schedule could cycle without ever shortening a step.
  // min_mu above kConvergedMu would never let a small decrease count as convergence.
  if (!(lm.initial_mu > 0) || !std::isfinite(lm.initial_mu) || !(lm.min_mu >= 0) ||
      !(lm.min_mu <= LevenbergOptions::kConvergedMu) || !(lm.decrease >= 1) || !(lm.increase > 1) ||
      !std::isfinite(lm.increase) || !std::isfinite(lm.decrease) || lm.max_rejections < 1)
    return fail(
        "solve: the Levenberg schedule needs initial_mu > 0, 0 <= min_mu <= 0.01, decrease >= 1, "
        "increase > 1 (finite) and max_rejections >= 1");
  return Ok{};
}

int solve_threads(const SolveOptions& opt) {
  return opt.threads > 0 ? opt.threads : std::max(1, int(std::thread::hardware_concurrency()));
}

struct GaussNewtonSolver::Layout {
  OverlapTopology topology;
  BlockSparseMatrix H;
  AlmWorkspace workspace;
  OverlapMoments moments;
  const Model* moments_of = nullptr;  // the model the moments are of; null: none yet
  std::vector<double> digest;         // and a digest of its patches' means and modes then
};

namespace {

// Per patch: sum and squared norm of its mean, sum of its modes (a model rebuilt at the same
// address, or changed in place without model_changed, shows in them).
std::vector<double> patch_digest(const Model& model) {
  std::vector<double> d;
  d.reserve(3 * model.patches.size());
  for (const Patch& p : model.patches) d.insert(d.end(), {p.mean.sum(), p.mean.squaredNorm(), p.modes.sum()});
  return d;
}

}  // namespace

GaussNewtonSolver::GaussNewtonSolver(OverlapAssembly overlap) : overlap_(overlap) {}
GaussNewtonSolver::~GaussNewtonSolver() = default;

Status GaussNewtonSolver::model_changed(const Model&) {
  if (layout_) layout_->moments_of = nullptr;
  return Ok{};
}

Result<SolveReport> GaussNewtonSolver::solve(const Model& model, const BoneState& bones, const ConstraintSet& c,
                                             std::vector<PatchParams>* params, const SolveOptions& opt) {
  if (auto st = validate_constraints(model, bones, c); !st) return st;
  if (auto st = validate_levenberg(opt.levenberg); !st) return st;
  if (params->size() != model.patches.size()) return fail("solve: parameters do not match the model's patches");
  if (opt.threads < 0) return fail("solve: threads must be >= 0 (0: the machine's cores)");
  const int K = int(model.patches.size()), n = 6 + model.modes;
  if (!layout_ || layout_->topology.fingerprint != overlap_fingerprint(model) || layout_->H.n != n) {
    layout_ = std::make_unique<Layout>();
    layout_->topology = overlap_topology(model);
    layout_->H = normal_equations_structure(model, n);
  }
  BlockSparseMatrix& H = layout_->H;
  const OverlapMoments* moments = nullptr;
  if (overlap_ == OverlapAssembly::kMoments) {
    std::vector<double> digest = patch_digest(model);
    if (layout_->moments_of != &model || layout_->digest != digest) {
      layout_->moments = overlap_moments(model, layout_->topology, solve_threads(opt));
      layout_->moments_of = &model;
      layout_->digest = std::move(digest);
    }
    moments = &layout_->moments;
  }
  AlmAssembly problem(model, bones, c, layout_->topology, &layout_->workspace, solve_threads(opt), moments);
  // With the bones as unknowns, x = (the patches' updates, c) and H has its border and corner.
  const int C = c.bones.count();
  Eigen::VectorXd bone_c = c.bones.c0;
  if (C == 0) H.border.resize(0, 0), H.corner.resize(0, 0);
  if (C > 0) {
    problem.set_bone_coefficients(bone_c);
    problem.anchor_released(*params);
  }
  SolveReport rep;
  rep.unknowns = K * n + C;
  rep.residuals = problem.residual_count();

  double energy = problem.energy(*params);
  if (!std::isfinite(energy)) return fail(kNotFiniteAtStart);
  rep.initial_energy = energy;
  const LevenbergOptions& lm = opt.levenberg;
  double mu = lm.initial_mu;
  for (int it = 0; it < opt.max_iterations; ++it) {
    ++rep.gn_iterations;
    Eigen::VectorXd g;
    if (C > 0) problem.set_bone_coefficients(bone_c);
    problem.normal_equations(*params, &H, &g);
    bool accepted = false;
    for (int attempt = 0; attempt < lm.max_rejections && !accepted; ++attempt) {
      Eigen::VectorXd dx;
      rep.pcg_iterations += pcg(H, mu, -g, &dx, opt.max_pcg_iterations, opt.pcg_tolerance, &rep.pcg_residual);
      std::vector<PatchParams> trial = *params;
      AlmProblem::apply_update(dx.head(K * n), n, &trial);
      const Eigen::VectorXd trial_c = bone_c + dx.tail(C);
      if (C > 0) problem.set_bone_coefficients(trial_c);
      const double e = problem.energy(trial);
      if (std::isfinite(e) && e <= energy) {
        const double decrease = (energy - e) / std::max(energy, 1e-300);
        const bool undamped = mu <= LevenbergOptions::kConvergedMu;
        *params = std::move(trial);
        bone_c = trial_c;
        energy = e;
        rep.accepted_energies.push_back(e);
        mu = std::max(mu / lm.decrease, lm.min_mu);
        accepted = true;
        // Converged: a step not shortened by damping gained too little, or nothing is left.
        if ((undamped && decrease < opt.relative_tolerance) || energy <= opt.absolute_tolerance) {
          rep.final_energy = energy;
          if (C > 0) rep.bone_coefficients = bone_c;
          return rep;
        }
      } else {
        mu *= lm.increase;  // reject: more damping, a shorter and safer step
      }
    }
    if (!accepted) break;  // no damping found a decrease: at a minimum to numerical precision
  }
  rep.final_energy = energy;
  if (C > 0) rep.bone_coefficients = bone_c;
  return rep;
}

}  // namespace facesculpt
