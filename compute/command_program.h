// The recorded command buffers of the solver and their replay (docs/design.md#vulkan).
//
// A solve is chunks of Gauss-Newton steps, recorded once and replayed for every solve:
//   first:  begin, predict, vertex, initial, then kFirstSteps steps, then the blend
//   more:   kMoreSteps steps, then the blend   (replayed while the device is not done)
//   finish: the blend only                     (when the step cap stopped the device)
// A step is assemble_pairs, assemble_diag, precondition, pcg, update, predict(trial),
// vertex(trial), accept; with the bones as unknowns bone_rows and assemble_bones after the
// assembly, bone_schur and bone_corner after precondition, and pcg_bones for pcg. A PCG call of
// more iterations than one dispatch may run (SolverKernels::pcg_slice) is its first dispatch
// and as many resuming ones as it needs, indirect, dispatching no workgroup once the call has
// ended (the stages' resuming ones return at once instead). The two kinds
// of solve have their own chunks, each recorded when a solve first needs it, so that a solve
// without bone unknowns neither waits on the bones' empty dispatches (about 50 us each on
// lavapipe) nor compiles their pipelines (llvmpipe compiles at a pipeline's first dispatch).
// Every step's kernels are dispatched indirectly with sizes accept.comp writes into the
// State buffer: once the device is done they are 0, the remaining steps cost an empty
// dispatch each, and the chunk's blend (sized the other way round) runs. After each chunk the
// host reads the 4-byte done flag (through the Transfer, which counts it). A solve can be
// waited for (solve) or driven from a frame loop (start, then advance without waiting). The stages (energy, assemble,
// pcg, show) are the same kernels one at a time, for the tests and for show().
#pragma once

#include <memory>
#include <vector>

#include "shader_interface.h"
#include "solver_kernels.h"
#include "vulkan/command_pool.h"
#include "vulkan/transfer.h"
#include "vulkan_solver.h"

namespace facesculpt {

// Ok when every PCG call of the solve whose state is `g` ended converged or at its cap; else
// which way one did not: a breakdown (the system's, a solve error) or a loop the driver cut
// short (the device's: ErrorKind::kDevice).
Status pcg_stopped_well(const gpu::State& g);

class CommandProgram {
 public:
  static constexpr int kFirstSteps = 4, kMoreSteps = 6;
  static constexpr int kPreamble = 4;  // begin, predict, vertex, initial
  // Per step, without and with the bones as unknowns, with one pcg dispatch; of them the
  // assembly's (assemble_pairs, assemble_diag, and bone_rows, assemble_bones), which a step
  // runs only after an acceptance.
  static constexpr int base_step_dispatches(bool bones) { return bones ? 12 : 8; }
  static constexpr int assembly_dispatches(bool bones) { return bones ? 4 : 2; }
  // A kPcg stage runs calls of at most this many iterations (the tests' PCG).
  static constexpr uint32_t kStagePcgIterations = 1000;
  // Per step as recorded: the base and the PCG's resuming dispatches.
  int step_dispatches(bool bones) const { return base_step_dispatches(bones) + pcg_dispatches_[bones] - 1; }

  enum class Stage {
    kEnergy,    // begin, predict, vertex, initial (E at the current parameters), blend, normals
    kAssemble,  // assemble_pairs, assemble_diag, bone_rows, assemble_bones at the current parameters
    kPcg,       // precondition, bone_schur, bone_corner, pcg, pcg_bones, update with the State's mu
    kShow,      // predict, blend, normals of the current parameters
  };

  // `state` is the State buffer (indirect arguments; its done flag read through `transfer`).
  // `profile`: a timestamp after every dispatch of a solve, for kernel_times().
  static Result<std::unique_ptr<CommandProgram>> create(CommandPool* pool, Transfer* transfer,
                                                        const SolverKernels* kernels, const Buffer* state,
                                                        const DeviceLayout& layout, bool profile);
  ~CommandProgram();

  // The buffers were rebound (grown): record everything again before the next replay.
  void invalidate() { solve_recorded_[0] = solve_recorded_[1] = stages_recorded_ = false; }

  // Replays one solve: the first chunk, further chunks while the device is not done and fewer
  // than `max_steps` steps ran, and the finish when the cap stopped it.
  struct Run {
    std::vector<int> chunks;  // which ran: 0 first, 1 more, 2 finish
    int dispatches_recorded = 0;
    int done_reads = 0;  // times the host read the done flag (after each chunk but a finish)
    bool bones = false;  // the bones were unknowns (their kernels ran)
  };
  Result<Run> solve(int max_steps, bool bones = false, int pcg_dispatches = 1);  // start, then advance until over
  // Submits the first chunk and returns (refused while a solve is in flight). `bones`: the
  // bones buffer asks for the bones as unknowns (for the counts and times). `pcg_dispatches`:
  // per step, for the solve's max_pcg (SolverKernels::pcg_dispatches); the chunks are recorded
  // again when it changes.
  Status start(int max_steps, bool bones = false, int pcg_dispatches = 1);
  // True once the solve is over; without `wait`, false while the device still works (the
  // next chunk is submitted when one ends). True with no solve in flight.
  Result<bool> advance(bool wait);
  bool running() const { return running_; }
  const Run& last_run() const { return run_; }
  Status run(Stage stage);
  // One dispatch of the pcg kernel (the joint one with `bones`) in calibration mode, waited for.
  Status run_pcg_calibration(bool bones);

  // Per kernel, the dispatches of `run` that did work and their time; the empty dispatches
  // after the device stopped are summed as "idle" (their cost is real too). Profile only.
  Result<std::vector<KernelTime>> kernel_times(const Run& run, const gpu::State& state) const;
  // Dispatches of a solve that did work, given its final state.
  static int dispatches_run(const gpu::State& state, bool bones);
  int recordings() const { return recordings_; }  // times a kind's solve chunks were recorded

 private:
  struct Chunk {
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    VkQueryPool queries = VK_NULL_HANDLE;
    std::vector<Kernel> timed;  // per dispatch, when profiling
    int dispatches = 0;         // in it: step_dispatches' count, which record_chunk checks
  };
  CommandProgram() = default;
  Status replay(int chunk);  // submits it, no wait
  Status begin(VkCommandBuffer cmd);
  void dispatch(VkCommandBuffer cmd, Kernel kernel, uint32_t push, uint32_t groups, VkDeviceSize indirect,
                Chunk* timed = nullptr);
  Status start_timing(Chunk* chunk);
  Status record_chunk(Chunk* chunk, bool start, int steps, bool bones);
  Status record_solve(bool bones);
  Status record_stages();
  void time_chunk(const Chunk& chunk, bool first, bool last, int* step, const gpu::State& g, bool bones,
                  const std::vector<uint64_t>& ts, std::vector<KernelTime>* times) const;

  VulkanContext* context_ = nullptr;
  CommandPool* pool_ = nullptr;  // its command buffers are ours; may go first (~VulkanSolver)
  Transfer* transfer_ = nullptr;
  const SolverKernels* kernels_ = nullptr;
  const Buffer* state_ = nullptr;
  uint32_t patches_ = 0, pair_groups_ = 0, patch_groups_ = 0, vertex_groups_ = 0, sample_groups_ = 0, bones_ = 0;
  bool profile_ = false;
  Chunk chunks_[2][3];              // [bones as unknowns][first, more, finish]
  VkCommandBuffer stages_[4] = {};  // per Stage
  VkCommandBuffer calibration_ = VK_NULL_HANDLE;
  bool solve_recorded_[2] = {false, false}, stages_recorded_ = false;
  int pcg_dispatches_[2] = {1, 1};  // per step, as the chunks of each kind were recorded
  // The solve in flight (or the last): what ran, the steps submitted so far, the cap.
  Run run_;
  int steps_ = 0, max_steps_ = 0;
  bool running_ = false;
  int recordings_ = 0;
  int recording_dispatches_ = 0;  // dispatch() calls since record_chunk began
};

}  // namespace facesculpt
