// The Vulkan compute backend of the ALM solve (docs/design.md#vulkan): Jacobian assembly into
// the block-sparse normal equations, block-Jacobi PCG, the Gauss-Newton update with its step
// acceptance, and the patch blending, all as GLSL compute kernels (compute/*.comp) on
// buffers that stay on the device. Command buffers recorded once run a whole solve; the
// device decides when to stop (indirect dispatches shrink to zero); the host reads a 4-byte
// done flag after each chunk of steps and 32 bytes of results at the end, and every byte it
// moves is counted where it moves (Buffer::write / read, HostTraffic). Float32 on the device; the CPU reference
// (engine/solver/gauss_newton) is double. Installed; the test hooks are in vulkan_solver_testing.h (not installed).
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "solver/solver.h"
#include "vulkan/vulkan_context.h"

namespace facesculpt {

struct VulkanSolverOptions {
  bool profile = false;  // a timestamp after every dispatch, for last_kernel_times()
  // Invocations per workgroup: 0 picks the subgroup size on a CPU device (lavapipe: see
  // compute/README.md) and 64 (256 for the PCG) on a GPU, capped at the device's workgroup
  // limit; a value above that limit fails create(), naming it. Any subgroup size works: the
  // kernels reduce over gl_NumSubgroups subgroups, whatever their width.
  int lanes = 0;
};

// What one call moved across the bus and ran.
struct SolveTraffic {
  uint64_t h2d_bytes = 0, d2h_bytes = 0;
  int dispatches_recorded = 0;  // in the replayed command buffers
  int dispatches_run = 0;       // of those, the non-empty ones
};

struct KernelTime {
  std::string kernel;
  int dispatches = 0;  // non-empty ones timed
  double ms = 0;       // summed over them
};

class CommandPool;
class CommandProgram;
class Transfer;
struct DeviceLayout;
struct SolverKernels;
struct UploadedInputs;

class VulkanSolver : public Solver {
 public:
  // Uploads the model's static data (patches, samples, adjacency) and builds the kernels.
  // `context` and `model` must outlive the solver. Models with more than 10 modes
  // (kMaxModes, compute/shader_interface.h) are refused.
  static Result<std::unique_ptr<VulkanSolver>> create(VulkanContext* context, const Model& model,
                                                      const VulkanSolverOptions& options = {});
  ~VulkanSolver() override;
  const char* name() const override { return "vulkan"; }
  // The bones as unknowns (ConstraintSet::bones) for models with at most gpu::kMaxBones (40)
  // bone coefficients; the solve reports the coefficients it ends at (NB floats read back).
  bool solves_bones() const override;

  // The Solver interface: uploads `params` if they differ from the device's, solves, and reads
  // them back (K x (12 + M) floats each way: use solve_resident to keep them on the device).
  Result<SolveReport> solve(const Model& model, const BoneState& bones, const ConstraintSet& constraints,
                            std::vector<PatchParams>* params, const SolveOptions& options) override;

  // Re-uploads the patch means (after baking rewrote them in the model this solver was made for).
  Status model_changed(const Model& model) override;

  // The parameters stay on the device between solves: keep is show() when `params` differ
  // from the device's, solve_kept is solve_resident.
  bool keeps_params() const override { return true; }
  Status keep(const std::vector<PatchParams>& params) override;
  Result<SolveReport> solve_kept(const BoneState& bones, const ConstraintSet& constraints,
                                 const SolveOptions& options) override {
    return solve_resident(bones, constraints, options);
  }
  Status submit_kept(const BoneState& bones, const ConstraintSet& constraints, const SolveOptions& options) override {
    return submit(bones, constraints, options);
  }
  Result<std::optional<SolveReport>> poll_kept(bool wait) override;

  // Warm-starts from the parameters on the device and leaves the result there; the face
  // buffer holds the blended result when it returns. Uploads only constraint records and bone
  // targets that changed since the last solve, plus 128 bytes of settings; reads the done
  // flag after each chunk (4 bytes) and 32 bytes of results.
  Result<SolveReport> solve_resident(const BoneState& bones, const ConstraintSet& constraints,
                                     const SolveOptions& options);
  // The same without blocking (docs/embedding.md): submit uploads the problem and starts the
  // solve; poll returns the report once it is over (nothing while the device still works)
  // and submits its next chunk when one ends; wait blocks until it is over. One solve at a
  // time: while one is in flight every other call but poll and wait is refused, and the face
  // buffer is being written.
  Status submit(const BoneState& bones, const ConstraintSet& constraints, const SolveOptions& options);
  Result<std::optional<SolveReport>> poll();
  Result<SolveReport> wait();
  bool in_flight() const;

  Status reset_to_rest();  // the model's rest parameters, copied on the device (no host bytes)
  // Uploads `params` and blends them into the face buffer (after an undo, say, which changes
  // the face without a solve).
  Status show(const std::vector<PatchParams>& params);
  Status set_params(const std::vector<PatchParams>& params);
  // set_params unless the device holds `params` already (as far as this solver knows).
  Status sync_params(const std::vector<PatchParams>& params);
  Result<std::vector<PatchParams>> read_params();
  // The blended face read back (#V positions; normals too when asked): for export and tests.
  Result<std::vector<Vec3>> read_face(std::vector<Vec3>* normals = nullptr);

  // For a renderer on the same device: #V vertices of {vec4 position (w 1), vec4 normal (w 0)},
  // 32 bytes each; usable as a vertex buffer and a storage buffer. Written by the compute
  // queue at the end of every solve (see docs/embedding.md for the barrier a reader needs).
  VkBuffer face_buffer() const;
  VkDeviceSize face_buffer_size() const;

  const SolveTraffic& last_traffic() const { return traffic_; }
  std::vector<KernelTime> last_kernel_times() const { return kernel_times_; }  // profile only
  std::string device_name() const { return context_->device_name(); }

 private:
  VulkanSolver();
  Status create_buffers();
  Status make_buffer(uint32_t binding, VkDeviceSize bytes, MemoryUse use, VkBufferUsageFlags extra = 0);
  Status upload_model();
  // On a CPU device: where llvmpipe's loop budget ends each pcg kernel's loop, into the
  // kernels' slices (docs/design.md#pcg-stop).
  Status calibrate_pcg();
  Status idle() const;  // refuses while a solve is in flight
  Status validate(const BoneState& bones, const ConstraintSet& constraints) const;
  bool holds(const std::vector<PatchParams>& params) const;  // the device has them, as far as known
  Status upload_constraints(const ConstraintSet& constraints);
  // `coefficients` (test hooks): the bones' coefficients to start from instead of c0.
  Status upload_problem(const BoneState& bones, const ConstraintSet& constraints, const SolveOptions& options,
                        const Eigen::VectorXd* coefficients = nullptr);
  Status upload_bones(const std::vector<Vec3>& points, const std::vector<Vec3>& directions,
                      const ConstraintSet& constraints, const Eigen::VectorXd* coefficients);
  template <class T>
  Status write_changed(std::vector<T> next, std::vector<T>* cache, Buffer* dst);
  Result<SolveReport> finish();
  Status stage(const BoneState& bones, const ConstraintSet& constraints,
               const Eigen::VectorXd* coefficients = nullptr);  // for the test hooks
  friend class VulkanSolverTesting;

  VulkanContext* context_ = nullptr;
  const Model* model_ = nullptr;
  VulkanSolverOptions options_;
  std::unique_ptr<DeviceLayout> layout_;
  std::unique_ptr<SolverKernels> kernels_;
  std::unique_ptr<CommandPool> commands_;
  std::unique_ptr<Transfer> transfer_;
  std::unique_ptr<CommandProgram> program_;
  std::vector<Buffer> buffers_;               // per binding (gpu::kBinding*)
  std::vector<BufferView> views_;             // per texel view (texel_views()), after the buffers they view
  Buffer rest_params_;                        // K x PS floats, the source of reset_to_rest
  std::unique_ptr<UploadedInputs> uploaded_;  // what the device holds of the per-solve inputs
  std::vector<PatchParams> params_cache_;     // the device's parameters, when known
  bool params_known_ = false;
  SolveTraffic traffic_;
  HostTraffic call_start_;  // the transfer's tally when the solve in flight was submitted
  uint64_t residuals_ = 0;  // of the solve in flight
  std::vector<KernelTime> kernel_times_;
};

}  // namespace facesculpt
