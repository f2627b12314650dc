#include "vulkan_solver_testing.h"

#include <cstring>

#include "command_program.h"
#include "device_layout.h"
#include "solve_inputs.h"
#include "solver_kernels.h"
#include "vulkan/transfer.h"

namespace facesculpt {

gpu::State VulkanSolverTesting::state() const {
  gpu::State g{};
  (void)s_.buffers_[gpu::kBindingState].read(0, &g, sizeof(g));  // a test hook: counted, not tallied
  return g;
}

int VulkanSolverTesting::recordings() const { return s_.program_->recordings(); }
CommandProgram::Run VulkanSolverTesting::last_run() const { return s_.program_->last_run(); }
int VulkanSolverTesting::step_dispatches(bool bones) const { return s_.program_->step_dispatches(bones); }
uint32_t VulkanSolverTesting::pcg_slice(bool bones) const { return s_.kernels_->pcg_slice[bones]; }
uint64_t VulkanSolverTesting::buffers_created() const { return s_.context_->buffers_created(); }
uint64_t VulkanSolverTesting::pipelines_created() const { return s_.kernels_->set->pipelines_created(); }

Result<std::vector<float>> VulkanSolverTesting::download(uint32_t binding, size_t floats) {
  std::vector<float> out(floats);
  if (auto st = s_.transfer_->download(s_.buffers_[binding], 0, out.data(), floats * 4); !st) return st;
  return out;
}

Result<VulkanSolverTesting::NormalEquations> VulkanSolverTesting::assemble(const BoneState& bones,
                                                                           const ConstraintSet& constraints,
                                                                           const Eigen::VectorXd* at) {
  if (auto st = s_.stage(bones, constraints, at); !st) return st;  // predictions and vertex means
  if (auto st = s_.program_->run(CommandProgram::Stage::kAssemble); !st) return st;
  const DeviceLayout& L = *s_.layout_;
  const uint32_t N = L.N, NP = L.NP, BS = N * NP;
  auto blocks = download(gpu::kBindingBlocks, size_t(L.K + 2 * L.P) * BS);
  if (!blocks) return blocks;
  auto g = download(gpu::kBindingGradient, size_t(L.K) * N);
  if (!g) return g;
  NormalEquations ne;
  ne.H.n = int(N);
  ne.H.cols.resize(L.K);
  ne.H.blocks.resize(L.K);
  for (uint32_t k = 0; k < L.K; ++k)
    for (uint32_t b = L.block_row[k]; b < L.block_row[k + 1]; ++b) {
      ne.H.cols[k].push_back(int(L.block_col[2 * b]));
      const float* B = blocks->data() + size_t(L.block_col[2 * b + 1]) * BS;  // rows NP apart
      using Rows = Eigen::Matrix<float, -1, -1, Eigen::RowMajor>;
      ne.H.blocks[k].push_back(
          Eigen::Map<const Rows, 0, Eigen::OuterStride<>>(B, N, N, Eigen::OuterStride<>(NP)).cast<double>());
    }
  ne.g = Eigen::Map<Eigen::VectorXf>(g->data(), g->size()).cast<double>();
  if (constraints.bones.count() > 0) {  // the border, after the bones buffer's inputs
    const size_t rows = size_t(L.K) * N, offset = L.bone_input_floats(), stride = L.bone_row_stride();
    auto b = download(gpu::kBindingBones, offset + rows * stride);
    if (!b) return b;
    using Rows = Eigen::Matrix<float, -1, -1, Eigen::RowMajor>;
    ne.border =
        Eigen::Map<const Rows, 0, Eigen::OuterStride<>>(b->data() + offset, rows, L.NB, Eigen::OuterStride<>(stride))
            .cast<double>();
  }
  return ne;
}

Result<Eigen::VectorXd> VulkanSolverTesting::pcg(double mu, int iterations, double tolerance, int* used) {
  if (iterations < 1 || uint32_t(iterations) > CommandProgram::kStagePcgIterations)
    return fail("vulkan solver testing: a PCG of " + std::to_string(iterations) + " iterations (1 to " +
                std::to_string(CommandProgram::kStagePcgIterations) + ")");
  gpu::SolveSettings settings{};
  if (auto st = s_.buffers_[gpu::kBindingSettings].read(0, &settings, sizeof(settings)); !st) return st;
  settings.max_pcg = uint32_t(iterations);
  settings.pcg_tol = float(tolerance);
  if (auto st = s_.buffers_[gpu::kBindingSettings].write(0, &settings, sizeof(settings)); !st) return st;
  gpu::State g = state();
  g.done = 0;
  g.mu = float(mu);
  g.pcg_iterations = 0;
  g.pcg_stop = 0;
  g.pcg_open = 0;
  g.pcg_resumes = 0;
  g.dispatch_pcg_resume[0] = 0;
  if (auto st = s_.buffers_[gpu::kBindingState].write(0, &g, sizeof(g)); !st) return st;
  if (auto st = s_.program_->run(CommandProgram::Stage::kPcg); !st) return st;
  const gpu::State after = state();
  if (used) *used = int(after.pcg_iterations);
  if (auto st = pcg_stopped_well(after); !st) return st;
  const DeviceLayout& L = *s_.layout_;
  // x is first in Cg, NP floats per patch; the bones' step after the six vectors.
  const bool bones = !s_.uploaded_->bone_inputs.empty() && s_.uploaded_->bone_inputs[0] != 0;
  const size_t KNP = size_t(L.K) * L.NP, C = bones ? L.NB : 0;
  auto x = download(gpu::kBindingCg, 6 * KNP + C);
  if (!x) return x;
  Eigen::VectorXd out(L.K * L.N + C);
  for (uint32_t k = 0; k < L.K; ++k)
    for (uint32_t l = 0; l < L.N; ++l) out[k * L.N + l] = (*x)[k * L.NP + l];
  for (size_t i = 0; i < C; ++i) out[L.K * L.N + i] = (*x)[6 * KNP + i];
  return out;
}

Result<double> VulkanSolverTesting::energy(const BoneState& bones, const ConstraintSet& constraints,
                                           const Eigen::VectorXd* at) {
  if (auto st = s_.stage(bones, constraints, at); !st) return st;
  return double(state().e_initial);
}

}  // namespace facesculpt
