#include "solver/alm_assembly.h"

#include <algorithm>
#include <cmath>

#include "parallel_for.h"
#include "solver/overlap_moments.h"

namespace facesculpt {
namespace {

constexpr int kVertexChunk = 1024;  // vertices per task of the per-vertex loops
constexpr int kChunk = 64;          // vertices per stacked product of the overlap assembly

// FNV-1a over 32-bit words.
struct Fnv {
  uint64_t h = 1469598103934665603ull;
  void add(uint32_t x) {
    for (int i = 0; i < 4; ++i) h = (h ^ ((x >> (8 * i)) & 0xff)) * 1099511628211ull;
  }
};

}  // namespace

uint64_t overlap_fingerprint(const Model& model) {
  Fnv f;
  f.add(uint32_t(model.mean_face.size()));
  f.add(uint32_t(model.patches.size()));
  for (const Patch& p : model.patches) {
    f.add(uint32_t(p.vertices.size()));
    for (int v : p.vertices) f.add(uint32_t(v));
    f.add(uint32_t(p.neighbours.size()));
    for (int b : p.neighbours) f.add(uint32_t(b));
  }
  return f.h;
}

OverlapTopology overlap_topology(const Model& model) {
  OverlapTopology T;
  const int K = int(model.patches.size()), V = int(model.mean_face.size());
  T.entry_offset.assign(K + 1, 0);
  for (int k = 0; k < K; ++k) T.entry_offset[k + 1] = T.entry_offset[k] + int(model.patches[k].vertices.size());
  const int E = T.entry_offset[K];
  T.entry_vertex.resize(E);
  T.owner_offset.assign(V + 1, 0);
  for (int k = 0; k < K; ++k)
    for (size_t i = 0; i < model.patches[k].vertices.size(); ++i) {
      const int v = model.patches[k].vertices[i];
      T.entry_vertex[T.entry_offset[k] + int(i)] = v;
      ++T.owner_offset[v + 1];
    }
  for (int v = 0; v < V; ++v) T.owner_offset[v + 1] += T.owner_offset[v];
  // Entries in ascending order, so a vertex's owners come in ascending patch order.
  T.owner_entry.resize(E);
  std::vector<int> fill(T.owner_offset.begin(), T.owner_offset.end() - 1);
  for (int e = 0; e < E; ++e) T.owner_entry[fill[T.entry_vertex[e]]++] = e;
  T.entry_owners.resize(E);
  T.entry_patch.resize(E);
  std::vector<int>& entry_patch = T.entry_patch;
  for (int k = 0; k < K; ++k)
    for (int e = T.entry_offset[k]; e < T.entry_offset[k + 1]; ++e) entry_patch[e] = k;
  for (int e = 0; e < E; ++e)
    T.entry_owners[e] = T.owner_offset[T.entry_vertex[e] + 1] - T.owner_offset[T.entry_vertex[e]];
  // Every owner pair of every vertex, grouped by patch pair (a, b), vertices in order within one.
  struct Shared {
    int a, b, ea, eb;
  };
  std::vector<Shared> all;
  for (int v = 0; v < V; ++v)
    for (int i = T.owner_offset[v]; i < T.owner_offset[v + 1]; ++i)
      for (int j = i + 1; j < T.owner_offset[v + 1]; ++j) {
        const int ea = T.owner_entry[i], eb = T.owner_entry[j];
        all.push_back({entry_patch[ea], entry_patch[eb], ea, eb});
      }
  std::stable_sort(all.begin(), all.end(),
                   [](const Shared& x, const Shared& y) { return x.a != y.a ? x.a < y.a : x.b < y.b; });
  T.patch_pairs.assign(K + 1, 0);
  T.pair_offset.push_back(0);
  for (size_t s = 0; s < all.size(); ++s) {
    if (s == 0 || all[s].a != all[s - 1].a || all[s].b != all[s - 1].b) {
      if (s > 0) T.pair_offset.push_back(int(s));
      T.pairs.push_back({all[s].a, all[s].b});
      ++T.patch_pairs[all[s].a + 1];
    }
    T.shared.push_back({all[s].ea, all[s].eb});
  }
  if (!all.empty()) T.pair_offset.push_back(int(all.size()));
  for (int k = 0; k < K; ++k) T.patch_pairs[k + 1] += T.patch_pairs[k];
  T.fingerprint = overlap_fingerprint(model);
  return T;
}

AlmAssembly::AlmAssembly(const Model& model, const BoneState& bones, const ConstraintSet& constraints,
                         const OverlapTopology& topology, AlmWorkspace* workspace, int threads,
                         const OverlapMoments* moments)
    : model_(model),
      topo_(topology),
      moments_(moments),
      others_(model, bones, constraints, AlmProblem::Overlap::kLeftOut),
      patch_terms_(model.patches.size()),
      w_overlap_(constraints.weights.overlap),
      threads_(std::max(1, threads)),
      n_(6 + model.modes),
      M_(model.modes),
      x_(workspace->x),
      p_(workspace->p),
      B_(workspace->B),
      xbar_(workspace->xbar) {
  for (size_t t = 0; t < others_.terms().size(); ++t) patch_terms_[others_.terms()[t].a].push_back(int(t));
  const int E = topo_.entry_offset.back();
  x_.resize(3, E);
  p_.resize(3, E);
  B_.resize(3, E * M_);
  xbar_.resize(3, model.mean_face.size());
}

int AlmAssembly::residual_count() const {
  return others_.residual_count() + (w_overlap_ > 0 ? 3 * int(topo_.shared.size()) : 0);
}

void AlmAssembly::predict(const std::vector<PatchParams>& P, bool jacobians) {
  parallel_for(int(model_.patches.size()), threads_, [&](int k) {
    const Patch& patch = model_.patches[k];
    const PatchParams& q = P[k];
    const int e0 = topo_.entry_offset[k], n = topo_.entry_offset[k + 1] - e0;
    // Column-major 3n x M modes read as 3 x nM: column i + m n is entry i's mode m (D_i's
    // column m), so a whole patch is a few matrix products:
    //   U = mean^T + [D alpha], X = R U + t, [R D] = R [D].
    using Matrix3X = Eigen::Matrix<double, 3, Eigen::Dynamic>;
    const Eigen::VectorXd Da = patch.modes * q.alpha;
    const Matrix3X U = patch.mean.transpose() + Eigen::Map<const Matrix3X>(Da.data(), 3, n);
    auto ru = p_.middleCols(e0, n);
    ru.noalias() = q.R * U;
    x_.middleCols(e0, n) = ru.colwise() + q.t;
    if (jacobians)
      B_.middleCols(e0 * M_, n * M_).noalias() = q.R * Eigen::Map<const Matrix3X>(patch.modes.data(), 3, n * M_);
  });
  const int V = int(xbar_.cols()), chunks = (V + kVertexChunk - 1) / kVertexChunk;
  parallel_for(chunks, threads_, [&](int c) {
    for (int v = c * kVertexChunk; v < std::min(V, (c + 1) * kVertexChunk); ++v) {
      Vec3 sum = Vec3::Zero();
      const int o0 = topo_.owner_offset[v], o1 = topo_.owner_offset[v + 1];
      for (int o = o0; o < o1; ++o) sum += x_.col(topo_.owner_entry[o]);
      xbar_.col(v) = sum / std::max(1, o1 - o0);
    }
  });
}

double AlmAssembly::overlap_energy() const {
  if (!(w_overlap_ > 0)) return 0;
  const int V = int(xbar_.cols()), chunks = (V + kVertexChunk - 1) / kVertexChunk;
  std::vector<double> partial(chunks, 0.0);
  parallel_for(chunks, threads_, [&](int c) {
    double s = 0;
    for (int v = c * kVertexChunk; v < std::min(V, (c + 1) * kVertexChunk); ++v) {
      const int o0 = topo_.owner_offset[v], o1 = topo_.owner_offset[v + 1];
      double d = 0;
      for (int o = o0; o < o1; ++o) d += (x_.col(topo_.owner_entry[o]) - xbar_.col(v)).squaredNorm();
      s += (o1 - o0) * d;  // c_v sum_i |x_i - xbar_v|^2
    }
    partial[c] = s;
  });
  double e = 0;
  for (double s : partial) e += s;
  return w_overlap_ * e;
}

template <class Matrix>
void AlmAssembly::jacobian_rows(int e, double s, Matrix* A, int r) const {
  // J = [-[p]x, I, B] with p = R u and B = R D (columns i + m n_k of patch k's block).
  const double px = s * p_(0, e), py = s * p_(1, e), pz = s * p_(2, e);
  auto J = A->middleRows(r, 3);
  J.template leftCols<3>() << 0, pz, -py, -pz, 0, px, py, -px, 0;
  J.template middleCols<3>(3) = s * Eigen::Matrix3d::Identity();
  const int k = topo_.entry_patch[e], e0 = topo_.entry_offset[k], n = topo_.entry_offset[k + 1] - e0;
  const int base = e0 * M_ + (e - e0);
  for (int m = 0; m < M_; ++m) J.col(6 + m) = s * B_.col(base + m * n);
}

double AlmAssembly::energy(const std::vector<PatchParams>& P) {
  predict(P, false);
  const int K = int(model_.patches.size());
  std::vector<double> partial(K, 0.0);
  parallel_for(K, threads_, [&](int k) {
    Eigen::VectorXd r;
    for (int t : patch_terms_[k]) {
      others_.evaluate(others_.terms()[t], P[k], nullptr, &r, nullptr, nullptr);
      partial[k] += r.squaredNorm();
    }
  });
  double e = overlap_energy() + others_.bone_energy();
  for (double s : partial) e += s;
  return e;
}

void AlmAssembly::normal_equations(const std::vector<PatchParams>& P, BlockSparseMatrix* H, Eigen::VectorXd* g) {
  predict(P, true);
  const int K = int(model_.patches.size()), n = n_;
  for (auto& row : H->blocks)
    for (auto& b : row) b.setZero();
  const int C = others_.bone_count();
  g->setZero(K * n + C);
  // The bones' coupling: patch a's rows of the border are its own; its anatomy terms' parts
  // of the corner and of g_c are summed per patch, then in patch order (no thread decides).
  std::vector<Eigen::MatrixXd> corner_part(C > 0 ? K : 0);
  std::vector<Eigen::VectorXd> gc_part(C > 0 ? K : 0);
  if (C > 0) {
    H->border.setZero(K * n, C);
    H->corner.setZero(C, C);
  }
  const double w = w_overlap_;
  parallel_for(K, threads_, [&](int a) {
    Eigen::MatrixXd& Haa = H->at(a, a);
    auto ga = g->segment(a * n, n);
    Eigen::VectorXd r;
    Eigen::MatrixXd J, A, Ab, Jc;
    for (int t : patch_terms_[a]) {
      const AlmProblem::Term& term = others_.terms()[t];
      others_.evaluate(term, P[a], nullptr, &r, &J, nullptr);
      Haa.noalias() += J.transpose().lazyProduct(J);
      ga.noalias() += J.transpose().lazyProduct(r);
      if (C > 0 && term.kind == AlmProblem::Term::kAnatomy) {
        if (corner_part[a].size() == 0) corner_part[a].setZero(C, C), gc_part[a].setZero(C);
        others_.bone_jacobian(term, P[a], &Jc);
        H->border.middleRows(a * n, n).noalias() += J.transpose() * Jc;
        corner_part[a].noalias() += Jc.transpose() * Jc;
        gc_part[a].noalias() += Jc.transpose() * r;
      }
    }
    if (!(w > 0)) return;
    if (moments_) {
      // H from the moments; g_a += w c J_a^T (x_a - xbar) per vertex, with
      // J^T r = (p x r, r, B^T r) for J = [-[p]x, I, B].
      // Mode m's columns of the patch's B are one contiguous 3 n vector, so the modes' part is
      // one product: g_modes = [B_0 .. B_M-1]^T vec(r).
      add_overlap_block(*moments_, a, P[a], P[a], w, &Haa);
      const int e0 = topo_.entry_offset[a], e1 = topo_.entry_offset[a + 1], na = e1 - e0;
      Eigen::Matrix<double, 3, Eigen::Dynamic> rs(3, na);
      Vec3 rot = Vec3::Zero(), trans = Vec3::Zero();
      for (int e = e0; e < e1; ++e) {
        const int c = topo_.entry_owners[e];
        if (c < 2) {
          rs.col(e - e0).setZero();
          continue;
        }
        const Vec3 r = (w * c) * (x_.col(e) - xbar_.col(topo_.entry_vertex[e]));
        rs.col(e - e0) = r;
        rot += Vec3(p_.col(e)).cross(r);
        trans += r;
      }
      ga.head<3>() += rot;
      ga.segment<3>(3) += trans;
      ga.tail(M_).noalias() +=
          Eigen::Map<const Eigen::MatrixXd>(B_.data() + 3 * size_t(e0) * M_, 3 * na, M_).transpose() *
          Eigen::Map<const Eigen::VectorXd>(rs.data(), 3 * na);
      for (int p = topo_.patch_pairs[a]; p < topo_.patch_pairs[a + 1]; ++p) {
        const int b = topo_.pairs[p][1];
        Eigen::MatrixXd& Hab = H->at(a, b);
        add_overlap_block(*moments_, K + p, P[a], P[b], -w, &Hab);
        H->at(b, a) = Hab.transpose();
      }
      return;
    }
    // The overlap rows of patch a's shared vertices, kChunk vertices at a time, scaled so
    // that A^T A and A^T y are its diagonal block and gradient:
    //   rows sqrt(w (c - 1)) J_a,  y = sqrt(w) c / sqrt(c - 1) (x_a - xbar).
    // The chunks keep the scratch small and allocated once.
    A.resize(3 * kChunk, n);
    Ab.resize(3 * kChunk, n);
    Eigen::VectorXd y(3 * kChunk);
    const int e0 = topo_.entry_offset[a], e1 = topo_.entry_offset[a + 1];
    for (int e = e0, rows = 0; e <= e1; ++e) {
      if (rows == 3 * kChunk || (e == e1 && rows > 0)) {
        Haa.noalias() += A.topRows(rows).transpose() * A.topRows(rows);
        ga.noalias() += A.topRows(rows).transpose() * y.head(rows);
        rows = 0;
      }
      if (e == e1) break;
      const int c = topo_.entry_owners[e];
      if (c < 2) continue;
      jacobian_rows(e, std::sqrt(w * (c - 1)), &A, rows);
      y.segment<3>(rows) = (std::sqrt(w) * c / std::sqrt(c - 1.0)) * (x_.col(e) - xbar_.col(topo_.entry_vertex[e]));
      rows += 3;
    }
    // H_ab = -w sum over the shared vertices J_a^T J_b, and H_ba its transpose.
    for (int p = topo_.patch_pairs[a]; p < topo_.patch_pairs[a + 1]; ++p) {
      const int s0 = topo_.pair_offset[p], s1 = topo_.pair_offset[p + 1], b = topo_.pairs[p][1];
      Eigen::MatrixXd& Hab = H->at(a, b);
      for (int s = s0; s < s1; s += kChunk) {
        const int m = std::min(kChunk, s1 - s);
        for (int i = 0; i < m; ++i) {
          jacobian_rows(topo_.shared[s + i][0], 1.0, &A, 3 * i);
          jacobian_rows(topo_.shared[s + i][1], 1.0, &Ab, 3 * i);
        }
        Hab.noalias() -= w * (A.topRows(3 * m).transpose() * Ab.topRows(3 * m));
      }
      H->at(b, a) = Hab.transpose();
    }
  });
  if (C == 0) return;
  auto gc = g->tail(C);
  for (int a = 0; a < K; ++a)
    if (corner_part[a].size() > 0) H->corner += corner_part[a], gc += gc_part[a];
  Eigen::VectorXd gb = Eigen::VectorXd::Zero(C);
  others_.add_bone_terms(&H->corner, &gb);
  gc += gb;
}

}  // namespace facesculpt
