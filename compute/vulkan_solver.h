// The Vulkan compute backend of the ALM solve (issue 5): Jacobian assembly into the block-sparse
// normal equations, block-Jacobi PCG, the Gauss-Newton update with its step acceptance, and the
// patch blending, all as GLSL compute kernels (compute/*.comp) on buffers that stay on the
// device. One command buffer, recorded once, runs a whole solve; the device decides when to
// stop (indirect dispatches shrink to zero), and the host reads back 32 bytes of results.
// Float32 on the device; the CPU reference (engine/solver/gauss_newton) is double.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "solver/gauss_newton.h"
#include "solver/solver.h"
#include "vulkan/kernel_set.h"
#include "vulkan/vulkan_context.h"

namespace facesculpt {

struct VulkanSolverOptions {
  bool profile = false;  // a timestamp after every dispatch, for last_kernel_times()
  // Invocations per workgroup: 0 picks 1 on a CPU device (lavapipe: see compute/common.glsl)
  // and 64 (256 for the PCG) on a GPU.
  int lanes = 0;
};

// What one call moved across the bus and ran.
struct SolveTraffic {
  uint64_t h2d_bytes = 0, d2h_bytes = 0;
  int dispatches_recorded = 0;  // in the replayed command buffer
  int dispatches_run = 0;       // of those, the non-empty ones
};

struct KernelTime {
  std::string kernel;
  int dispatches = 0;  // non-empty ones timed
  double ms = 0;       // summed over them
};

class VulkanSolver : public Solver {
 public:
  // Uploads the model's static data (patches, samples, adjacency) and builds the kernels.
  // `context` must outlive the solver. Models with more than 10 modes are refused.
  static Result<std::unique_ptr<VulkanSolver>> create(VulkanContext* context, const Model& model,
                                                      const VulkanSolverOptions& options = {});
  ~VulkanSolver() override;
  const char* name() const override { return "vulkan"; }

  // The Solver interface: uploads `params` if they differ from the device's, solves, and reads
  // them back (K x (12 + M) floats each way: use solve_resident to keep them on the device).
  Result<SolveReport> solve(const Model& model, const BoneState& bones, const ConstraintSet& constraints,
                            std::vector<PatchParams>* params, const SolveOptions& options) override;

  // Re-uploads the patch means (after baking rewrote them in the model this solver was made for).
  Status model_changed(const Model& model) override;

  // Warm-starts from the parameters on the device and leaves the result there; the face
  // buffer holds the blended result when it returns. Uploads only constraint records and bone
  // targets that changed since the last solve, plus 112 bytes of settings; reads 32 bytes.
  Result<SolveReport> solve_resident(const BoneState& bones, const ConstraintSet& constraints,
                                     const SolveOptions& options);

  Status reset_to_rest();  // the model's rest parameters, copied on the device (no host bytes)
  // Uploads `params` and blends them into the face buffer (after an undo, say, which changes
  // the face without a solve).
  Status show(const std::vector<PatchParams>& params);
  Status set_params(const std::vector<PatchParams>& params);
  Result<std::vector<PatchParams>> read_params();
  // The blended face read back (#V positions; normals too when asked): for export and tests.
  Result<std::vector<Vec3>> read_face(std::vector<Vec3>* normals = nullptr);

  // For a renderer on the same device: #V vertices of {vec4 position (w 1), vec4 normal (w 0)},
  // 32 bytes each; usable as a vertex buffer and a storage buffer. Written by the compute
  // queue at the end of every solve (see docs/embedding.md for the barrier a reader needs).
  VkBuffer face_buffer() const { return face_.handle(); }
  VkDeviceSize face_buffer_size() const { return face_.size(); }

  const SolveTraffic& last_traffic() const { return traffic_; }
  std::vector<KernelTime> last_kernel_times() const { return kernel_times_; }  // profile only
  int recordings() const { return recordings_; }  // times the solve command buffer was recorded
  uint64_t buffers_created() const { return context_->buffers_created(); }
  uint64_t pipelines_created() const { return kernels_->pipelines_created(); }
  std::string device_name() const { return context_->device_name(); }

  // Stages, for the tests that hold each kernel to the CPU reference (current parameters).
  struct NormalEquations {
    BlockSparseMatrix H;  // diagonal and neighbour blocks, both triangles
    Eigen::VectorXd g;    // K N
  };
  Result<NormalEquations> assemble(const BoneState& bones, const ConstraintSet& constraints);
  // PCG with Levenberg mu on the last assembled system: at most `iterations`, stopping at a
  // relative residual of `tolerance` (0: never); the iterations used in *used.
  Result<Eigen::VectorXd> pcg(double mu, int iterations, double tolerance = 0, int* used = nullptr);
  // E at the current parameters; also blends them into the face buffer.
  Result<double> energy(const BoneState& bones, const ConstraintSet& constraints);

 private:
  VulkanSolver() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  VulkanContext* context_ = nullptr;
  std::unique_ptr<KernelSet> kernels_;
  Buffer face_;
  SolveTraffic traffic_;
  std::vector<KernelTime> kernel_times_;
  int recordings_ = 0;
  friend struct VulkanSolverAccess;
};

}  // namespace facesculpt
