#include "command_program.h"

#include <algorithm>
#include <cstddef>
#include <string>

namespace facesculpt {
namespace {

constexpr int kFirst = 0, kMore = 1, kFinish = 2;
// Indirect dispatch arguments in the State buffer.
constexpr VkDeviceSize kDiagArgs = offsetof(gpu::State, dispatch_diag),
                       kPairsArgs = offsetof(gpu::State, dispatch_pairs),
                       kPatchesArgs = offsetof(gpu::State, dispatch_patches),
                       kVerticesArgs = offsetof(gpu::State, dispatch_vertices),
                       kOneArgs = offsetof(gpu::State, dispatch_one),
                       kPatchGroupsArgs = offsetof(gpu::State, dispatch_patch_groups),
                       kFinalArgs = offsetof(gpu::State, dispatch_final),
                       kBoneRowsArgs = offsetof(gpu::State, dispatch_bone_rows),
                       kBoneBorderArgs = offsetof(gpu::State, dispatch_bone_border),
                       kBoneSchurArgs = offsetof(gpu::State, dispatch_bone_schur),
                       kBoneCornerArgs = offsetof(gpu::State, dispatch_bone_corner),
                       kPcgResumeArgs = offsetof(gpu::State, dispatch_pcg_resume);

}  // namespace

// A PCG call ends converged or at its cap; the device flags one that ended otherwise
// (shader_interface.h, docs/design.md#pcg-stop). A loop the driver cut short is the device's
// failure (the editor goes on on the CPU); a breakdown is the system's.
Status pcg_stopped_well(const gpu::State& g) {
  const std::string figures = " (" + std::to_string(g.pcg_iterations) +
                              " PCG iterations in the solve, the last call's " + "relative residual " +
                              std::to_string(g.pcg_residual) + ")";
  if (g.pcg_stop & gpu::kPcgBreakdown)
    return fail(
        "the solve's PCG met a direction of non-positive curvature: the damped system is not positive "
        "definite or not finite" +
        figures);
  if (g.pcg_stop & gpu::kPcgCutShort)
    return Error{
        "vulkan solver: a PCG call ended neither converged nor at its iteration cap: the driver ended its "
        "loop" +
            figures,
        ErrorKind::kDevice};
  return Ok{};
}

Result<std::unique_ptr<CommandProgram>> CommandProgram::create(CommandPool* pool, Transfer* transfer,
                                                               const SolverKernels* kernels, const Buffer* state,
                                                               const DeviceLayout& layout, bool profile) {
  std::unique_ptr<CommandProgram> p(new CommandProgram());
  p->context_ = pool->context();
  p->pool_ = pool;
  p->transfer_ = transfer;
  p->kernels_ = kernels;
  p->state_ = state;
  p->patches_ = layout.K;
  p->pair_groups_ = kernels->groups(layout.K + layout.P);
  p->patch_groups_ = kernels->groups(layout.K);
  p->vertex_groups_ = layout.vertex_groups();
  p->sample_groups_ = kernels->groups(layout.S);
  p->bones_ = layout.NB;
  p->profile_ = profile;
  for (auto& kind : p->chunks_)
    for (Chunk& c : kind) {
      auto cmd = pool->allocate();
      if (!cmd) return cmd;
      c.cmd = *cmd;
    }
  for (VkCommandBuffer* s : {&p->stages_[0], &p->stages_[1], &p->stages_[2], &p->stages_[3], &p->calibration_}) {
    auto cmd = pool->allocate();
    if (!cmd) return cmd;
    *s = *cmd;
  }
  return p;
}

CommandProgram::~CommandProgram() {
  for (const auto& kind : chunks_)
    for (const Chunk& c : kind)
      if (c.queries) context_->vk().DestroyQueryPool(context_->device(), c.queries, nullptr);
}

Status CommandProgram::begin(VkCommandBuffer cmd) {
  if (auto st = begin_commands(context_->vk(), cmd); !st) return st;
  const VkDescriptorSet set = kernels_->set->set();
  context_->vk().CmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, kernels_->set->layout(), 0, 1, &set, 0,
                                       nullptr);
  return Ok{};
}

// `kernel` with push value `push`: `groups` workgroups, or indirectly from the State buffer at
// offset `indirect` when that is not 0; then a barrier, and a timestamp when `timed`.
void CommandProgram::dispatch(VkCommandBuffer c, Kernel kernel, uint32_t push, uint32_t groups, VkDeviceSize indirect,
                              Chunk* timed) {
  ++recording_dispatches_;
  context_->vk().CmdBindPipeline(c, VK_PIPELINE_BIND_POINT_COMPUTE, kernels_->pipeline(kernel));
  context_->vk().CmdPushConstants(c, kernels_->set->layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, 4, &push);
  if (indirect) context_->vk().CmdDispatchIndirect(c, state_->handle(), indirect);
  else if (groups) context_->vk().CmdDispatch(c, groups, 1, 1);
  compute_barrier(context_->vk(), c);
  if (timed) {
    context_->vk().CmdWriteTimestamp(c, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, timed->queries,
                                     static_cast<uint32_t>(timed->timed.size()) + 1);
    timed->timed.push_back(kernel);
  }
}

// A fresh query pool with a timestamp before the chunk's first dispatch and one after each.
Status CommandProgram::start_timing(Chunk* ch) {
  VkDevice d = context_->device();
  if (ch->queries) context_->vk().DestroyQueryPool(d, ch->queries, nullptr);
  ch->queries = VK_NULL_HANDLE;
  VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
  qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
  qi.queryCount = ch->dispatches + 1;
  if (VkResult r = context_->vk().CreateQueryPool(d, &qi, nullptr, &ch->queries); r != VK_SUCCESS)
    return vk_fail("vulkan: vkCreateQueryPool", r);
  context_->vk().CmdResetQueryPool(ch->cmd, ch->queries, 0, qi.queryCount);
  context_->vk().CmdWriteTimestamp(ch->cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, ch->queries, 0);
  return Ok{};
}

// One chunk: the start (when `start`), `steps` Gauss-Newton steps (with the bones' kernels when
// `bones`), and the blend (indirect: it runs once the device is done; always when `steps` is 0).
Status CommandProgram::record_chunk(Chunk* ch, bool start, int steps, bool bones) {
  VkCommandBuffer c = ch->cmd;
  if (auto st = begin(c); !st) return st;
  // The timestamps' count; what was recorded is counted below.
  ch->dispatches = (start ? kPreamble : 0) + step_dispatches(bones) * steps + 2;
  recording_dispatches_ = 0;
  ch->timed.clear();
  Chunk* ts = profile_ ? ch : nullptr;
  if (ts)
    if (auto st = start_timing(ch); !st) return st;
  if (start) {
    dispatch(c, kBegin, gpu::kAcceptBegin, 1, 0, ts);
    dispatch(c, kPredict, gpu::kSlotCurrent, patches_, 0, ts);
    dispatch(c, kVertex, gpu::kSlotCurrent, vertex_groups_, 0, ts);
    dispatch(c, kInitial, gpu::kAcceptInitial, 1, 0, ts);
  }
  for (int i = 0; i < steps; ++i) {
    dispatch(c, kPairs, 0, 0, kPairsArgs, ts);  // first: assemble_diag adds its diagonal overlap blocks
    dispatch(c, kDiag, 0, 0, kDiagArgs, ts);
    if (bones) {
      dispatch(c, kBoneRows, 0, 0, kBoneRowsArgs, ts);
      dispatch(c, kBoneBorder, 0, 0, kBoneBorderArgs, ts);
    }
    dispatch(c, kPrecondition, 0, 0, kPatchGroupsArgs, ts);
    if (bones) {
      dispatch(c, kBoneSchur, 0, 0, kBoneSchurArgs, ts);  // after precondition: W = D^-1 B
      dispatch(c, kBoneCorner, 0, 0, kBoneCornerArgs, ts);
    }
    // Each pcg pipeline also returns at once unless the bones' header is its kind; a resuming
    // one, unless the call is still open.
    for (int d = 0; d < pcg_dispatches_[bones]; ++d)
      dispatch(c, bones ? kPcgBones : kPcg, kernels_->pcg_push(bones, d == 0 ? gpu::kPcgStart : gpu::kPcgResume), 0,
               d == 0 ? kOneArgs : kPcgResumeArgs, ts);
    dispatch(c, kUpdate, 0, 0, kOneArgs, ts);
    dispatch(c, kPredict, gpu::kSlotTrial, 0, kPatchesArgs, ts);
    dispatch(c, kVertex, gpu::kSlotTrial, 0, kVerticesArgs, ts);
    dispatch(c, kAccept, gpu::kAcceptStep, 0, kOneArgs, ts);
  }
  dispatch(c, kBlend, 0, steps ? 0 : vertex_groups_, steps ? kFinalArgs : 0, ts);
  dispatch(c, kNormals, 0, steps ? 0 : vertex_groups_, steps ? kFinalArgs : 0, ts);
  host_read_barrier(context_->vk(), c);
  if (auto st = end_commands(context_->vk(), c); !st) return st;
  if (recording_dispatches_ != ch->dispatches)
    return fail("vulkan solver: a chunk recorded " + std::to_string(recording_dispatches_) + " dispatches, not " +
                std::to_string(ch->dispatches));
  return Ok{};
}

Status CommandProgram::record_solve(bool bones) {
  Chunk* kind = chunks_[bones];
  if (auto st = record_chunk(&kind[kFirst], true, kFirstSteps, bones); !st) return st;
  if (auto st = record_chunk(&kind[kMore], false, kMoreSteps, bones); !st) return st;
  if (auto st = record_chunk(&kind[kFinish], false, 0, bones); !st) return st;
  solve_recorded_[bones] = true;
  ++recordings_;
  return Ok{};
}

Status CommandProgram::record_stages() {
  struct Step {
    Kernel kernel;
    uint32_t push, groups;
  };
  const uint32_t K = patches_, VG = vertex_groups_;
  std::vector<Step> pcg = {{kPrecondition, 0, patch_groups_}, {kBoneSchur, 0, K}, {kBoneCorner, 0, bones_}};
  for (bool b : {false, true})
    for (uint32_t d = 0; d < kernels_->pcg_dispatches(b, kStagePcgIterations); ++d)
      pcg.push_back({b ? kPcgBones : kPcg, kernels_->pcg_push(b, d == 0 ? gpu::kPcgStart : gpu::kPcgResume), 1});
  pcg.push_back({kUpdate, 0, 1});
  const std::vector<Step> programs[4] = {
      {{kBegin, gpu::kAcceptBegin, 1},
       {kPredict, gpu::kSlotCurrent, K},
       {kVertex, gpu::kSlotCurrent, VG},
       {kInitial, gpu::kAcceptInitial, 1},
       {kBlend, 0, VG},
       {kNormals, 0, VG}},
      {{kPairs, 0, pair_groups_}, {kDiag, 0, K}, {kBoneRows, 0, sample_groups_}, {kBoneBorder, 0, K}},
      pcg,
      {{kPredict, gpu::kSlotCurrent, K}, {kBlend, 0, VG}, {kNormals, 0, VG}},
  };
  for (int s = 0; s < 4; ++s) {
    if (auto st = begin(stages_[s]); !st) return st;
    for (const Step& d : programs[s]) dispatch(stages_[s], d.kernel, d.push, d.groups, 0);
    host_read_barrier(context_->vk(), stages_[s]);
    if (auto st = end_commands(context_->vk(), stages_[s]); !st) return st;
  }
  stages_recorded_ = true;
  return Ok{};
}

Status CommandProgram::replay(int chunk) {
  run_.chunks.push_back(chunk);
  const Chunk& c = chunks_[run_.bones][chunk];
  run_.dispatches_recorded += c.dispatches;
  return pool_->submit(c.cmd);
}

Status CommandProgram::start(int max_steps, bool bones, int pcg_dispatches) {
  if (running_) return fail("vulkan solver: a solve is in flight (poll or wait for it first)");
  if (pcg_dispatches != pcg_dispatches_[bones]) {
    pcg_dispatches_[bones] = std::max(pcg_dispatches, 1);
    solve_recorded_[bones] = false;
  }
  if (!solve_recorded_[bones])
    if (auto st = record_solve(bones); !st) return st;
  run_ = {};
  run_.bones = bones;
  max_steps_ = max_steps;
  steps_ = kFirstSteps;
  if (auto st = replay(kFirst); !st) return st;
  running_ = true;
  return Ok{};
}

// After each chunk the host reads the 4-byte done flag: done, or the step cap reached (then
// the finish blends what there is), ends the solve; else the next chunk goes.
Result<bool> CommandProgram::advance(bool wait) {
  if (!running_) return true;
  auto stop = [&](const auto& failed) {  // a failed submission or read ends the solve, its kind kept
    running_ = false;
    return Error{failed.error(), failed.kind()};
  };
  for (;;) {
    if (wait) {
      if (auto st = pool_->wait(); !st) return stop(st);
    } else {
      auto ready = pool_->poll();
      if (!ready) return stop(ready);
      if (!*ready) return false;
    }
    if (run_.chunks.back() == kFinish) break;
    uint32_t done = 0;
    if (auto st = transfer_->read(*state_, offsetof(gpu::State, done), &done, 4); !st) return stop(st);
    ++run_.done_reads;
    if (done) break;
    const bool more = steps_ < max_steps_;
    if (more) steps_ += kMoreSteps;
    if (auto st = replay(more ? kMore : kFinish); !st) return stop(st);
  }
  running_ = false;
  return true;
}

Result<CommandProgram::Run> CommandProgram::solve(int max_steps, bool bones, int pcg_dispatches) {
  if (auto st = start(max_steps, bones, pcg_dispatches); !st) return st;
  if (auto r = advance(true); !r) return r;
  return run_;
}

Status CommandProgram::run(Stage stage) {
  if (running_) return fail("vulkan solver: a solve is in flight (poll or wait for it first)");
  if (!stages_recorded_)
    if (auto st = record_stages(); !st) return st;
  return pool_->submit_and_wait(stages_[int(stage)]);
}

Status CommandProgram::run_pcg_calibration(bool bones) {
  if (running_) return fail("vulkan solver: a solve is in flight (poll or wait for it first)");
  if (auto st = begin(calibration_); !st) return st;
  dispatch(calibration_, bones ? kPcgBones : kPcg, gpu::kPcgCalibrate, 1, 0);
  host_read_barrier(context_->vk(), calibration_);
  if (auto st = end_commands(context_->vk(), calibration_); !st) return st;
  return pool_->submit_and_wait(calibration_);
}

int CommandProgram::dispatches_run(const gpu::State& g, bool bones) {
  // Per step the kernels after the assembly always run; the assembly only for a step that
  // follows an acceptance (a Gauss-Newton iteration); a PCG's resuming dispatches when its call
  // was still open; accept's blend once at the end.
  const int assembly = assembly_dispatches(bones), rest = base_step_dispatches(bones) - assembly;
  return kPreamble + assembly * int(g.gn_iterations) + rest * int(g.steps) + int(g.pcg_resumes) + 2;
}

// The timestamps `ts` of `chunk` into `times` (per Kernel, then idle); `*step` is the global
// step index of the chunk's first step, advanced past it.
void CommandProgram::time_chunk(const Chunk& c, bool first, bool last, int* step, const gpu::State& g, bool bones,
                                const std::vector<uint64_t>& ts, std::vector<KernelTime>* times) const {
  const double period = context_->properties().limits.timestampPeriod * 1e-6;  // ms per tick
  const size_t start = first ? kPreamble : 0;
  for (size_t i = 0; i < c.timed.size(); ++i) {
    const Kernel k = c.timed[i];
    const bool in_steps = i >= start && i < c.timed.size() - 2;
    const int s = *step + int(i - start) / step_dispatches(bones);
    const bool blend = k == kBlend || k == kNormals;
    const bool live = in_steps ? s < int(g.steps) : !blend || last;
    const bool assembly = k == kDiag || k == kPairs || k == kBoneRows || k == kBoneBorder;
    const bool counted = live && !(assembly && (*times)[k].dispatches >= int(g.gn_iterations));
    KernelTime& t = live ? (*times)[k] : (*times)[kKernelCount];
    t.dispatches += counted ? 1 : 0;
    t.ms += (ts[i + 1] - ts[i]) * period;
  }
  *step += int(c.timed.size() - start - 2) / step_dispatches(bones);
}

Result<std::vector<KernelTime>> CommandProgram::kernel_times(const Run& run, const gpu::State& g) const {
  std::vector<KernelTime> times(kKernelCount + 1);
  for (int k = 0; k < kKernelCount; ++k) times[k].kernel = kernel_name(Kernel(k));
  times[kKernelCount].kernel = "idle";
  int step = 0;
  for (size_t r = 0; r < run.chunks.size(); ++r) {
    const Chunk& c = chunks_[run.bones][run.chunks[r]];
    std::vector<uint64_t> ts(c.timed.size() + 1);
    if (VkResult res =
            context_->vk().GetQueryPoolResults(context_->device(), c.queries, 0, uint32_t(ts.size()), ts.size() * 8,
                                               ts.data(), 8, VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT);
        res != VK_SUCCESS)
      return vk_fail("vulkan: vkGetQueryPoolResults", res);
    // A chunk replayed twice holds only its last replay's timestamps; each replay is counted with them.
    time_chunk(c, run.chunks[r] == kFirst, run.chunks[r] == run.chunks.back(), &step, g, run.bones, ts, &times);
  }
  std::vector<KernelTime> out;
  for (auto& t : times)
    if (t.dispatches || t.ms > 0) out.push_back(t);
  return out;
}

}  // namespace facesculpt
