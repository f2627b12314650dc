// Test hooks of the Vulkan backend (not installed): each stage of a solve run alone, so that
// the tests can hold every kernel to the CPU reference on the same data, and the counters
// that show a repeated solve replays what it recorded.
#pragma once

#include <Eigen/Dense>

#include "command_program.h"
#include "shader_interface.h"
#include "solver/gauss_newton.h"
#include "vulkan_solver.h"

namespace facesculpt {

class VulkanSolverTesting {
 public:
  explicit VulkanSolverTesting(VulkanSolver* solver) : s_(*solver) {}

  struct NormalEquations {
    BlockSparseMatrix H;     // diagonal and neighbour blocks, both triangles
    Eigen::VectorXd g;       // K N (the patches' rows)
    Eigen::MatrixXd border;  // K N x NB with the bones as unknowns, else empty
  };
  // H = J^T J and g = J^T r at the device's current parameters (and the bones' coefficients
  // `at`, c0 when null).
  Result<NormalEquations> assemble(const BoneState& bones, const ConstraintSet& constraints,
                                   const Eigen::VectorXd* at = nullptr);
  // PCG with Levenberg mu on the last assembled system: at most `iterations`, stopping at a
  // relative residual of `tolerance` (0: never); the iterations used in *used. K N rows, then
  // the NB bones' with the bones as unknowns.
  Result<Eigen::VectorXd> pcg(double mu, int iterations, double tolerance = 0, int* used = nullptr);
  // E at the current parameters (and coefficients `at`); also blends them into the face buffer.
  Result<double> energy(const BoneState& bones, const ConstraintSet& constraints, const Eigen::VectorXd* at = nullptr);

  // The solve's state on the device (after solve_resident: its counters and final mu).
  gpu::State state() const;
  int recordings() const;                 // times the solve's command buffers were recorded
  CommandProgram::Run last_run() const;   // the chunks the last solve replayed, its done-flag reads
  int step_dispatches(bool bones) const;  // per Gauss-Newton step, as the last solve of the kind recorded them
  uint32_t pcg_slice(bool bones) const;   // CG iterations per pcg dispatch (0: no limit)
  uint64_t buffers_created() const;
  uint64_t pipelines_created() const;

 private:
  Result<std::vector<float>> download(uint32_t binding, size_t floats);
  VulkanSolver& s_;
};

}  // namespace facesculpt
