#include "vulkan_solver.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "solver/bone_frame.h"

namespace facesculpt {
namespace {

const std::vector<uint32_t> kPredictSpv = {
#include "predict.comp.inc"
};
const std::vector<uint32_t> kVertexSpv = {
#include "vertex.comp.inc"
};
const std::vector<uint32_t> kAcceptSpv = {
#include "accept.comp.inc"
};
const std::vector<uint32_t> kDiagSpv = {
#include "assemble_diag.comp.inc"
};
const std::vector<uint32_t> kPairsSpv = {
#include "assemble_pairs.comp.inc"
};
const std::vector<uint32_t> kPcgSpv = {
#include "pcg.comp.inc"
};
const std::vector<uint32_t> kPreconditionSpv = {
#include "precondition.comp.inc"
};
const std::vector<uint32_t> kUpdateSpv = {
#include "update.comp.inc"
};
const std::vector<uint32_t> kBlendSpv = {
#include "blend.comp.inc"
};
const std::vector<uint32_t> kNormalsSpv = {
#include "normals.comp.inc"
};

constexpr int kMaxModes = 10;
constexpr uint32_t kProjectionBit = 0x80000000u;

// Buffer bindings: the same numbers as compute/common.glsl.
enum Binding : uint32_t {
  kSolveParams, kState, kPatchInfo, kEntryMean, kEntryModes, kEntryInfo, kOwnerOffset, kOwnerEntry, kPairInfo,
  kPairShared, kBlockRow, kBlockCol, kSampleInfo, kSampleData, kSampleTarget, kInvVariance, kParams, kBlocks,
  kGradient, kCg, kMinv, kPartials, kConstraints, kFace, kTriangles, kVertexTriOffset, kVertexTri, kTerms, kXs,
  kVertexMean, kBindings
};

// std430 mirrors of the shaders' structs.
struct GpuSolveParams {
  float view_projection[16];  // column-major
  float w_projection, w_position, w_overlap, w_anatomy;
  float w_tikhonov, rel_tol, abs_tol, pcg_tol;
  uint32_t num_constraints, max_gn, max_pcg, reserved;
};
static_assert(sizeof(GpuSolveParams) == 112);

struct GpuState {  // the first 64 bytes of State
  float e_initial, e_current;
  uint32_t gn_iterations, pcg_iterations;
  uint32_t done, steps, accepted, cur;
  float mu;
  uint32_t attempts, need_assembly;
  float e_trial;
  uint32_t pad[4];
};
constexpr VkDeviceSize kStateBytes = 64 + 6 * 16;
constexpr VkDeviceSize kReportBytes = 32;  // what a solve reads back
// Indirect dispatch arguments in State.
constexpr VkDeviceSize kDispatchDiag = 64, kDispatchPairs = 80, kDispatchPatches = 96, kDispatchVertices = 112,
                       kDispatchOne = 128, kDispatchFinal = 144;

struct GpuConstraint {
  float tx, ty, tz, weight;
  uint32_t vertex_kind;
  bool operator==(const GpuConstraint& o) const { return std::memcmp(this, &o, sizeof(*this)) == 0; }
};
static_assert(sizeof(GpuConstraint) == 20);

struct GpuTarget {  // bone point (w: the E_A weight's factor) and bone-to-skin direction of one sample
  float p[4], n[4];
  bool operator==(const GpuTarget& o) const { return std::memcmp(this, &o, sizeof(*this)) == 0; }
};

enum Kernel {
  kBegin, kPredict, kVertex, kInitial, kDiag, kPairs, kPrecondition, kPcg, kUpdate, kAccept, kBlend, kNormals,
  kKernelCount
};
const char* kKernelNames[] = {"begin", "predict", "vertex", "initial", "assemble_diag", "assemble_pairs",
                              "precondition", "pcg", "update", "accept", "blend", "normals"};
constexpr int kPreamble = 4, kStepDispatches = 8;  // begin, predict, vertex, initial; per step
// Steps per command buffer: after each chunk the host reads the 4-byte done flag; a chunk's
// unneeded steps still cost an empty dispatch each (~50 us on lavapipe), so chunks are short.
constexpr int kFirstSteps = 4, kMoreSteps = 6;

}  // namespace

struct VulkanSolver::Impl {
  const Model* model = nullptr;
  VulkanSolverOptions options;
  uint32_t K = 0, M = 0, V = 0, E = 0, S = 0, P = 0, N = 0, PS = 0;
  std::vector<int> pipeline;             // per Kernel: the KernelSet index
  std::vector<Buffer> buffers;           // per Binding
  Buffer rest_params;                    // K * PS floats
  Buffer staging_up, staging_down;       // utility transfers
  VkCommandPool pool = VK_NULL_HANDLE;
  // A solve is the first chunk (the start and kFirstSteps steps), then as many further chunks
  // of kMoreSteps steps as the device still needs, then the finish (blend) only if the step
  // cap stopped it. Each chunk ends with the blend, dispatched only once the device is done.
  struct Chunk {
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    VkQueryPool queries = VK_NULL_HANDLE;
    std::vector<Kernel> timed;  // per dispatch, when profiling
    int dispatches = 0;
  };
  Chunk first, more, finish;
  bool chunks_recorded = false;
  VkCommandBuffer show_cmd = VK_NULL_HANDLE;  // predictions and the blend of the current parameters
  VkCommandBuffer energy_cmd = VK_NULL_HANDLE, assemble_cmd = VK_NULL_HANDLE,
                  pcg_cmd = VK_NULL_HANDLE, util_cmd = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  bool aux_recorded = false;
  uint32_t constraint_capacity = 0;
  std::vector<GpuConstraint> constraint_cache;
  std::vector<GpuTarget> target_cache;
  std::vector<int> sample_order;         // device sample j = model sample sample_order[j]
  std::vector<PatchParams> params_cache; // what the device holds, when known
  bool params_known = false;
  uint64_t overlap_rows = 0;             // 3 per pair of patches sharing a vertex

  uint32_t partial_count() const { return K + (V + 63) / 64; }  // predict: one per patch; vertex: per 64
  uint32_t terms_capacity = 0;     // uint32 words
  std::vector<uint32_t> terms_cache;
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> owner_of;  // per vertex: (patch, local)
};

namespace {

Status check(VkResult r, const char* what) {
  if (r != VK_SUCCESS) return vk_fail(std::string("vulkan: ") + what, r);
  return Ok{};
}

}  // namespace

VulkanSolver::~VulkanSolver() {
  if (!impl_ || !context_) return;
  VkDevice d = context_->device();
  vkQueueWaitIdle(context_->queue());
  for (auto* c : {&impl_->first, &impl_->more, &impl_->finish})
    if (c->queries) vkDestroyQueryPool(d, c->queries, nullptr);
  if (impl_->fence) vkDestroyFence(d, impl_->fence, nullptr);
  if (impl_->pool) vkDestroyCommandPool(d, impl_->pool, nullptr);
}

// ---- helpers bound to one solver -------------------------------------------------------------
struct VulkanSolverAccess {
  VulkanSolver& s;
  VulkanSolver::Impl& I() { return *s.impl_; }
  VkDevice dev() { return s.context_->device(); }

  Status submit(VkCommandBuffer cmd) {
    VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cmd;
    if (auto st = check(vkResetFences(dev(), 1, &I().fence), "vkResetFences"); !st) return st;
    if (auto st = check(vkQueueSubmit(s.context_->queue(), 1, &si, I().fence), "vkQueueSubmit"); !st) return st;
    return check(vkWaitForFences(dev(), 1, &I().fence, VK_TRUE, UINT64_MAX), "vkWaitForFences");
  }

  Result<VkCommandBuffer> begin_util() {
    VkCommandBuffer c = I().util_cmd;
    vkResetCommandBuffer(c, 0);
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    if (auto st = check(vkBeginCommandBuffer(c, &bi), "vkBeginCommandBuffer"); !st) return fail(st.error());
    return c;
  }

  static void host_barrier(VkCommandBuffer c) {
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(c, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
  }

  Status ensure_staging(Buffer* b, VkDeviceSize bytes, VkBufferUsageFlags usage, MemoryUse use) {
    if (b->handle() && b->size() >= bytes) return Ok{};
    auto nb = s.context_->create_buffer(std::max<VkDeviceSize>(bytes, 1 << 16), usage, use);
    if (!nb) return fail(nb.error());
    *b = std::move(*nb);
    return Ok{};
  }

  // Host -> device; direct when the buffer is mapped, else through the staging buffer.
  Status upload(Buffer& dst, VkDeviceSize offset, const void* data, VkDeviceSize bytes) {
    if (bytes == 0) return Ok{};
    if (dst.host_visible()) {
      std::memcpy(static_cast<char*>(dst.mapped()) + offset, data, bytes);
      return Ok{};
    }
    if (auto st = ensure_staging(&I().staging_up, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryUse::kUpload); !st)
      return st;
    std::memcpy(I().staging_up.mapped(), data, bytes);
    auto c = begin_util();
    if (!c) return fail(c.error());
    VkBufferCopy region{0, offset, bytes};
    vkCmdCopyBuffer(*c, I().staging_up.handle(), dst.handle(), 1, &region);
    vkEndCommandBuffer(*c);
    return submit(*c);
  }

  // Device -> host through the readback staging buffer.
  Status download(Buffer& src, VkDeviceSize offset, void* data, VkDeviceSize bytes) {
    if (auto st = ensure_staging(&I().staging_down, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::kReadback); !st)
      return st;
    auto c = begin_util();
    if (!c) return fail(c.error());
    VkBufferCopy region{offset, 0, bytes};
    vkCmdCopyBuffer(*c, src.handle(), I().staging_down.handle(), 1, &region);
    host_barrier(*c);
    vkEndCommandBuffer(*c);
    if (auto st = submit(*c); !st) return st;
    std::memcpy(data, I().staging_down.mapped(), bytes);
    return Ok{};
  }

  GpuState state() {
    GpuState g;
    std::memcpy(&g, I().buffers[kState].mapped(), sizeof(g));
    return g;
  }

  template <class T>
  Status upload_vector(Binding b, const std::vector<T>& v) {
    return upload(I().buffers[b], 0, v.data(), v.size() * sizeof(T));
  }

  Status make_buffer(Binding b, VkDeviceSize bytes, MemoryUse use, VkBufferUsageFlags extra = 0) {
    auto buf = s.context_->create_buffer(
        bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | extra,
        use);
    if (!buf) return fail(buf.error());
    I().buffers[b] = std::move(*buf);
    s.kernels_->bind(b, I().buffers[b].handle());
    return Ok{};
  }

  // Dispatch `kernel` with push value `push`: `groups` workgroups, or indirectly from the
  // State buffer at offset `indirect` when that is not 0.
  void dispatch(VkCommandBuffer c, Kernel kernel, uint32_t push, uint32_t groups, VkDeviceSize indirect,
                VulkanSolver::Impl::Chunk* timed = nullptr) {
    vkCmdBindPipeline(c, VK_PIPELINE_BIND_POINT_COMPUTE, s.kernels_->pipeline(I().pipeline[kernel]));
    vkCmdPushConstants(c, s.kernels_->layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, 4, &push);
    if (indirect) vkCmdDispatchIndirect(c, I().buffers[kState].handle(), indirect);
    else if (groups) vkCmdDispatch(c, groups, 1, 1);
    compute_barrier(c);
    if (timed) {
      vkCmdWriteTimestamp(c, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, timed->queries,
                          static_cast<uint32_t>(timed->timed.size()) + 1);
      timed->timed.push_back(kernel);
    }
  }

  Status begin_record(VkCommandBuffer c) {
    vkResetCommandBuffer(c, 0);
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    if (auto st = check(vkBeginCommandBuffer(c, &bi), "vkBeginCommandBuffer"); !st) return st;
    const VkDescriptorSet set = s.kernels_->set();
    vkCmdBindDescriptorSets(c, VK_PIPELINE_BIND_POINT_COMPUTE, s.kernels_->layout(), 0, 1, &set, 0, nullptr);
    return Ok{};
  }

  // One chunk of a solve: the start (when `start`), `steps` Gauss-Newton steps, and the blend
  // (indirect: it runs once the device is done; always when `steps` is 0). Indirect sizes let
  // the device skip the steps it no longer needs.
  Status record_chunk(VulkanSolver::Impl::Chunk* ch, bool start, int steps) {
    VkCommandBuffer c = ch->cmd;
    if (auto st = begin_record(c); !st) return st;
    ch->dispatches = (start ? kPreamble : 0) + kStepDispatches * steps + 2;
    ch->timed.clear();
    VulkanSolver::Impl::Chunk* ts = I().options.profile ? ch : nullptr;
    if (ts) {
      if (ch->queries) vkDestroyQueryPool(dev(), ch->queries, nullptr);
      VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
      qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
      qi.queryCount = ch->dispatches + 1;
      if (auto st = check(vkCreateQueryPool(dev(), &qi, nullptr, &ch->queries), "vkCreateQueryPool"); !st) return st;
      vkCmdResetQueryPool(c, ch->queries, 0, qi.queryCount);
      vkCmdWriteTimestamp(c, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, ch->queries, 0);
    }
    const uint32_t vgroups = (I().V + 63) / 64;
    if (start) {
      dispatch(c, kBegin, 0, 1, 0, ts);
      dispatch(c, kPredict, 0, I().K, 0, ts);
      dispatch(c, kVertex, 0, vgroups, 0, ts);
      dispatch(c, kInitial, 1, 1, 0, ts);
    }
    for (int i = 0; i < steps; ++i) {
      dispatch(c, kDiag, 0, 0, kDispatchDiag, ts);
      dispatch(c, kPairs, 0, 0, kDispatchPairs, ts);
      dispatch(c, kPrecondition, 0, 0, kDispatchOne, ts);
      dispatch(c, kPcg, 0, 0, kDispatchOne, ts);
      dispatch(c, kUpdate, 0, 0, kDispatchOne, ts);
      dispatch(c, kPredict, 1, 0, kDispatchPatches, ts);
      dispatch(c, kVertex, 1, 0, kDispatchVertices, ts);
      dispatch(c, kAccept, 2, 0, kDispatchOne, ts);
    }
    dispatch(c, kBlend, 0, steps ? 0 : vgroups, steps ? kDispatchFinal : 0, ts);
    dispatch(c, kNormals, 0, steps ? 0 : vgroups, steps ? kDispatchFinal : 0, ts);
    host_barrier(c);
    return check(vkEndCommandBuffer(c), "vkEndCommandBuffer");
  }

  Status record_solve() {
    if (auto st = record_chunk(&I().first, true, kFirstSteps); !st) return st;
    if (auto st = record_chunk(&I().more, false, kMoreSteps); !st) return st;
    if (auto st = record_chunk(&I().finish, false, 0); !st) return st;
    I().chunks_recorded = true;
    ++s.recordings_;
    return Ok{};
  }

  // The stage command buffers the tests use.
  Status record_aux() {
    {
      VkCommandBuffer c = I().energy_cmd;
      if (auto st = begin_record(c); !st) return st;
      dispatch(c, kBegin, 0, 1, 0);
      dispatch(c, kPredict, 0, I().K, 0);
      dispatch(c, kVertex, 0, (I().V + 63) / 64, 0);
      dispatch(c, kInitial, 1, 1, 0);
      dispatch(c, kBlend, 0, (I().V + 63) / 64, 0);
      dispatch(c, kNormals, 0, (I().V + 63) / 64, 0);
      host_barrier(c);
      if (auto st = check(vkEndCommandBuffer(c), "vkEndCommandBuffer"); !st) return st;
    }
    {
      VkCommandBuffer c = I().assemble_cmd;
      if (auto st = begin_record(c); !st) return st;
      dispatch(c, kDiag, 0, I().K, 0);
      dispatch(c, kPairs, 0, I().P, 0);
      host_barrier(c);
      if (auto st = check(vkEndCommandBuffer(c), "vkEndCommandBuffer"); !st) return st;
    }
    {
      VkCommandBuffer c = I().pcg_cmd;
      if (auto st = begin_record(c); !st) return st;
      dispatch(c, kPrecondition, 0, 1, 0);
      dispatch(c, kPcg, 0, 1, 0);
      dispatch(c, kUpdate, 0, 1, 0);
      host_barrier(c);
      if (auto st = check(vkEndCommandBuffer(c), "vkEndCommandBuffer"); !st) return st;
    }
    {
      VkCommandBuffer c = I().show_cmd;
      if (auto st = begin_record(c); !st) return st;
      dispatch(c, kPredict, 0, I().K, 0);
      dispatch(c, kBlend, 0, (I().V + 63) / 64, 0);
      dispatch(c, kNormals, 0, (I().V + 63) / 64, 0);
      host_barrier(c);
      if (auto st = check(vkEndCommandBuffer(c), "vkEndCommandBuffer"); !st) return st;
    }
    I().aux_recorded = true;
    return Ok{};
  }

  // Writes the settings, and the constraint records and bone targets that changed.
  Status upload_problem(const BoneState& bones, const ConstraintSet& c, const SolveOptions& opt, uint64_t* bytes) {
    auto& im = I();
    const Model& model = *im.model;
    std::vector<GpuConstraint> records;
    records.reserve(c.positions.size() + c.projections.size());
    for (const auto& t : c.positions)
      records.push_back({float(t.target.x()), float(t.target.y()), float(t.target.z()), float(t.weight),
                         uint32_t(t.vertex)});
    for (const auto& t : c.projections)
      records.push_back({float(t.target.x()), float(t.target.y()), 0.0f, float(t.weight), uint32_t(t.vertex) | kProjectionBit});
    const uint32_t C = static_cast<uint32_t>(records.size());
    if (C > im.constraint_capacity) {  // grow: new buffers, and the recorded commands re-recorded
      uint32_t cap = std::max<uint32_t>(im.constraint_capacity * 2, C);
      if (auto st = make_buffer(kConstraints, VkDeviceSize(cap) * sizeof(GpuConstraint), MemoryUse::kUpload); !st) return st;
      im.constraint_capacity = cap;
      im.constraint_cache.clear();
      im.chunks_recorded = false;
      im.aux_recorded = false;
    }
    auto* dst = static_cast<GpuConstraint*>(im.buffers[kConstraints].mapped());
    for (uint32_t i = 0; i < C; ++i)
      if (i >= im.constraint_cache.size() || !(im.constraint_cache[i] == records[i])) {
        dst[i] = records[i];
        *bytes += sizeof(GpuConstraint);
      }
    im.constraint_cache = std::move(records);

    // Each patch's terms: (local entry, constraint) for every constraint on one of its vertices.
    std::vector<std::vector<std::pair<uint32_t, uint32_t>>> per_patch(im.K);
    const EnergyWeights& cw = c.weights;
    for (uint32_t i = 0; i < C; ++i) {
      const bool projection = im.constraint_cache[i].vertex_kind & kProjectionBit;
      if ((projection ? cw.projection : cw.position) <= 0) continue;  // as the CPU reference: no term
      for (auto [k, local] : im.owner_of[im.constraint_cache[i].vertex_kind & ~kProjectionBit])
        per_patch[k].push_back({local, i});
    }
    std::vector<uint32_t> terms(im.K + 1, 0);
    for (uint32_t k = 0; k < im.K; ++k) terms[k + 1] = terms[k] + uint32_t(per_patch[k].size());
    for (const auto& list : per_patch)
      for (auto [local, i] : list) terms.insert(terms.end(), {local, i});
    if (terms.size() > im.terms_capacity) {
      const uint32_t cap = std::max<uint32_t>(im.terms_capacity * 2, uint32_t(terms.size()));
      if (auto st = make_buffer(kTerms, VkDeviceSize(cap) * 4, MemoryUse::kUpload); !st) return st;
      im.terms_capacity = cap;
      im.terms_cache.clear();
      im.chunks_recorded = false;
      im.aux_recorded = false;
    }
    auto* tw = static_cast<uint32_t*>(im.buffers[kTerms].mapped());
    for (size_t i = 0; i < terms.size(); ++i)
      if (i >= im.terms_cache.size() || im.terms_cache[i] != terms[i]) {
        tw[i] = terms[i];
        *bytes += 4;
      }
    im.terms_cache = std::move(terms);

    // Bone targets: the sample's point on the current bone and its direction in the triangle frame.
    std::vector<GpuTarget> targets(im.S);
    for (uint32_t j = 0; j < im.S; ++j) {
      const AnatomicalSample& a = model.samples[im.sample_order[j]];
      Vec3 p, n;
      sample_on_bone(a, a.bone == 0 ? model.skull : model.jaw, a.bone == 0 ? bones.skull : bones.jaw, &p, &n);
      const double scale = c.anatomy_scale.empty() ? 1.0 : c.anatomy_scale[im.sample_order[j]];
      targets[j] = {{float(p.x()), float(p.y()), float(p.z()), float(scale)}, {float(n.x()), float(n.y()), float(n.z()), 0}};
    }
    auto* tdst = static_cast<GpuTarget*>(im.buffers[kSampleTarget].mapped());
    for (uint32_t j = 0; j < im.S; ++j)
      if (j >= im.target_cache.size() || !(im.target_cache[j] == targets[j])) {
        tdst[j] = targets[j];
        *bytes += sizeof(GpuTarget);
      }
    im.target_cache = std::move(targets);

    GpuSolveParams p{};
    for (int i = 0; i < 16; ++i) p.view_projection[i] = float(c.view_projection(i % 4, i / 4));
    const EnergyWeights& w = c.weights;
    p.w_projection = float(w.projection);
    p.w_position = float(w.position);
    p.w_overlap = float(w.overlap);
    p.w_anatomy = float(w.anatomy);
    p.w_tikhonov = float(w.tikhonov);
    // A float32 energy resolves relative changes of about 1e-5 (overlap residuals of 0.01 mm
    // on coordinates of 100 mm), so smaller decreases are stopped on, and rises that small are
    // taken for convergence rather than retried with more damping.
    p.rel_tol = float(std::max(opt.relative_tolerance, 1e-5));
    p.abs_tol = float(opt.absolute_tolerance);
    // Float32 CG cannot reach a relative residual much below 1e-6; a tighter request only
    // spends iterations on rounding noise.
    p.pcg_tol = float(std::max(opt.pcg_tolerance, 1e-5));
    p.num_constraints = C;
    p.max_gn = uint32_t(std::max(opt.max_iterations, 1));
    p.max_pcg = uint32_t(std::max(opt.max_pcg_iterations, 1));
    std::memcpy(im.buffers[kSolveParams].mapped(), &p, sizeof(p));
    *bytes += sizeof(p);
    return Ok{};
  }

  // For the stage hooks: the problem uploaded, then the start of a solve (energy, predictions,
  // vertex means) and the blend at the current parameters.
  Status stage(const BoneState& bones, const ConstraintSet& constraints) {
    if (auto st = validate_constraints(*I().model, bones, constraints); !st) return st;
    uint64_t bytes = 0;
    if (auto st = upload_problem(bones, constraints, SolveOptions(), &bytes); !st) return st;
    if (!I().aux_recorded)
      if (auto st = record_aux(); !st) return st;
    return submit(I().energy_cmd);
  }

  void pack_params(const std::vector<PatchParams>& params, std::vector<float>* out) {
    const auto& im = I();
    out->assign(size_t(im.K) * im.PS, 0.0f);
    for (uint32_t k = 0; k < im.K; ++k) {
      float* q = out->data() + size_t(k) * im.PS;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) q[3 * r + c] = float(params[k].R(r, c));
      for (int i = 0; i < 3; ++i) q[9 + i] = float(params[k].t[i]);
      for (uint32_t m = 0; m < im.M; ++m) q[12 + m] = float(params[k].alpha[m]);
    }
  }
};

Result<std::unique_ptr<VulkanSolver>> VulkanSolver::create(VulkanContext* context, const Model& model,
                                                           const VulkanSolverOptions& options) {
  if (!context) return fail("vulkan solver: no context");
  if (model.modes < 1 || model.modes > kMaxModes)
    return fail("vulkan solver: the model has " + std::to_string(model.modes) + " modes; 1 to " +
                std::to_string(kMaxModes) + " are supported");
  if (model.patches.empty()) return fail("vulkan solver: the model has no patches");
  std::unique_ptr<VulkanSolver> s(new VulkanSolver());
  s->context_ = context;
  s->impl_ = std::make_unique<Impl>();
  VulkanSolverAccess a{*s};
  Impl& im = *s->impl_;
  im.model = &model;
  im.options = options;
  im.K = uint32_t(model.patches.size());
  im.M = uint32_t(model.modes);
  im.V = uint32_t(model.mean_face.size());
  im.S = uint32_t(model.samples.size());
  im.N = 6 + im.M;
  im.PS = 12 + im.M;
  const uint32_t K = im.K, M = im.M, V = im.V, N = im.N;

  // Entries: every patch's local vertices, patch after patch.
  std::vector<uint32_t> patch_offset(K + 1, 0);
  for (uint32_t k = 0; k < K; ++k) patch_offset[k + 1] = patch_offset[k] + uint32_t(model.patches[k].vertices.size());
  im.E = patch_offset[K];
  std::vector<float> entry_mean(size_t(im.E) * 4), entry_modes(size_t(im.E) * M * 4, 0.0f);
  std::vector<uint32_t> entry_info(size_t(im.E) * 2);
  std::vector<std::vector<uint32_t>> owners(V);
  im.owner_of.resize(V);
  for (uint32_t k = 0; k < K; ++k) {
    const Patch& p = model.patches[k];
    for (size_t i = 0; i < p.vertices.size(); ++i) {
      const uint32_t e = patch_offset[k] + uint32_t(i);
      for (int c = 0; c < 3; ++c) entry_mean[4 * e + c] = float(p.mean(i, c));
      entry_mean[4 * e + 3] = float(p.weight[i]);
      for (uint32_t m = 0; m < M; ++m)
        for (int c = 0; c < 3; ++c) entry_modes[(size_t(e) * M + m) * 4 + c] = float(p.modes(3 * i + c, m));
      entry_info[2 * e] = uint32_t(p.vertices[i]);
      entry_info[2 * e + 1] = k;
      owners[p.vertices[i]].push_back(e);
      im.owner_of[p.vertices[i]].push_back({k, uint32_t(i)});
    }
  }
  std::vector<uint32_t> owner_offset(V + 1, 0), owner_entry;
  owner_entry.reserve(im.E);
  for (uint32_t v = 0; v < V; ++v) {
    owner_offset[v + 1] = owner_offset[v] + uint32_t(owners[v].size());
    owner_entry.insert(owner_entry.end(), owners[v].begin(), owners[v].end());
    const uint64_t c = owners[v].size();
    if (c > 1) im.overlap_rows += 3 * c * (c - 1) / 2;  // a residual per pair of owners
  }
  // Neighbouring pairs and the vertices they share (entries in a, in b).
  std::vector<uint32_t> pair_info, pair_shared;
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> row_blocks(K);  // (column patch, block)
  for (uint32_t k = 0; k < K; ++k) row_blocks[k].push_back({k, k});
  for (uint32_t a = 0; a < K; ++a)
    for (int bn : model.patches[a].neighbours) {
      const uint32_t b = uint32_t(bn);
      if (b <= a) continue;
      const auto& va = model.patches[a].vertices;
      const auto& vb = model.patches[b].vertices;
      const uint32_t offset = uint32_t(pair_shared.size() / 2);
      for (size_t i = 0, j = 0; i < va.size() && j < vb.size();) {
        if (va[i] < vb[j]) ++i;
        else if (vb[j] < va[i]) ++j;
        else {
          pair_shared.push_back(patch_offset[a] + uint32_t(i++));
          pair_shared.push_back(patch_offset[b] + uint32_t(j++));
        }
      }
      const uint32_t p = uint32_t(pair_info.size() / 4);
      pair_info.insert(pair_info.end(), {a, b, offset, uint32_t(pair_shared.size() / 2) - offset});
      row_blocks[a].push_back({b, K + 2 * p});
      row_blocks[b].push_back({a, K + 2 * p + 1});
    }
  im.P = uint32_t(pair_info.size() / 4);
  std::vector<uint32_t> block_row(K + 1, 0), block_col;
  for (uint32_t k = 0; k < K; ++k) {
    std::sort(row_blocks[k].begin(), row_blocks[k].end());
    block_row[k + 1] = block_row[k] + uint32_t(row_blocks[k].size());
    for (auto [c, b] : row_blocks[k]) block_col.insert(block_col.end(), {c, b});
  }
  // Samples, grouped by patch.
  im.sample_order.resize(im.S);
  for (uint32_t j = 0; j < im.S; ++j) im.sample_order[j] = int(j);
  std::stable_sort(im.sample_order.begin(), im.sample_order.end(),
                   [&](int x, int y) { return model.samples[x].patch < model.samples[y].patch; });
  const uint32_t SD = 1 + 7 * M;
  std::vector<uint32_t> sample_info(size_t(im.S) * 4, 0), patch_info(size_t(K) * 4, 0);
  std::vector<float> sample_data(size_t(im.S) * SD);
  for (uint32_t k = 0; k < K; ++k) {
    patch_info[4 * k] = patch_offset[k];
    patch_info[4 * k + 1] = patch_offset[k + 1] - patch_offset[k];
  }
  for (uint32_t j = 0; j < im.S; ++j) {
    const AnatomicalSample& s = model.samples[im.sample_order[j]];
    sample_info[4 * j] = patch_offset[s.patch] + uint32_t(s.local);
    sample_info[4 * j + 1] = uint32_t(s.patch);
    float* d = sample_data.data() + size_t(j) * SD;
    d[0] = float(s.thickness);
    for (uint32_t m = 0; m < M; ++m) {
      d[1 + m] = float(s.d_thickness[m]);
      for (int c = 0; c < 3; ++c) {
        d[1 + M + 3 * m + c] = float(s.d_point(c, m));
        d[1 + 4 * M + 3 * m + c] = float(s.d_normal(c, m));
      }
    }
    uint32_t& first = patch_info[4 * s.patch + 2];
    if (patch_info[4 * s.patch + 3]++ == 0) first = j;
  }
  std::vector<float> inv_variance(size_t(K) * M);
  for (uint32_t k = 0; k < K; ++k)
    for (uint32_t m = 0; m < M; ++m) {
      const double var = model.patches[k].variance[m];
      inv_variance[k * M + m] = float(var > 0 ? 1.0 / var : 1.0);
    }
  // Triangles and the ones around each vertex, for the normals.
  const std::vector<Triangle> tris = triangulate(model.faces);
  std::vector<uint32_t> tri(tris.size() * 4, 0), vt_offset(V + 1, 0), vt;
  std::vector<std::vector<uint32_t>> around(V);
  for (size_t t = 0; t < tris.size(); ++t) {
    tri[4 * t] = tris[t].a;
    tri[4 * t + 1] = tris[t].b;
    tri[4 * t + 2] = tris[t].c;
    for (int v : {tris[t].a, tris[t].b, tris[t].c}) around[v].push_back(uint32_t(t));
  }
  for (uint32_t v = 0; v < V; ++v) {
    vt_offset[v + 1] = vt_offset[v] + uint32_t(around[v].size());
    vt.insert(vt.end(), around[v].begin(), around[v].end());
  }

  // Kernels.
  auto ks = KernelSet::create(context->device(), kBindings, 16);
  if (!ks) return fail(ks.error());
  s->kernels_ = std::move(*ks);
  VkPhysicalDeviceSubgroupProperties sg{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  p2.pNext = &sg;
  vkGetPhysicalDeviceProperties2(context->physical_device(), &p2);
  const uint32_t subgroup = sg.subgroupSize;
  const VkPhysicalDeviceLimits& lim = context->properties().limits;
  const uint32_t max_group = std::min(lim.maxComputeWorkGroupSize[0], lim.maxComputeWorkGroupInvocations);
  if (K > max_group)  // precondition and update run one workgroup of K invocations
    return fail("vulkan solver: " + std::to_string(K) + " patches; this device allows at most " +
                std::to_string(max_group));
  const bool cpu_device = context->properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
  const uint32_t lanes = std::min(max_group, options.lanes > 0 ? uint32_t(options.lanes) : cpu_device ? subgroup : 64u);
  const uint32_t pcg_lanes =
      std::min(max_group, options.lanes > 0 ? uint32_t(options.lanes) : cpu_device ? subgroup : 256u);
  const std::vector<uint32_t>* spv[kKernelCount] = {
      &kAcceptSpv, &kPredictSpv, &kVertexSpv, &kAcceptSpv, &kDiagSpv,  &kPairsSpv,
      &kPreconditionSpv, &kPcgSpv, &kUpdateSpv, &kAcceptSpv, &kBlendSpv, &kNormalsSpv};
  for (int k = 0; k < kKernelCount; ++k) {
    // begin, initial and accept are one kernel with a push-constant mode.
    if (k == kInitial || k == kAccept) {
      im.pipeline.push_back(im.pipeline[kBegin]);
      continue;
    }
    // precondition and update: one invocation per patch, in one workgroup.
    const uint32_t l = k == kPcg ? pcg_lanes : (k == kUpdate || k == kPrecondition) ? K : lanes;
    const std::vector<uint32_t> spec = {M, K, V, im.S, im.P, l, subgroup, im.E};
    auto idx = s->kernels_->add(kKernelNames[k], *spv[k], spec);
    if (!idx) return fail(idx.error());
    im.pipeline.push_back(*idx);
  }

  // Buffers.
  im.buffers.resize(kBindings);
  const VkDeviceSize f = 4;
  struct Alloc { Binding b; VkDeviceSize bytes; MemoryUse use; VkBufferUsageFlags extra; };
  const Alloc allocs[] = {
      {kSolveParams, sizeof(GpuSolveParams), MemoryUse::kUpload, 0},
      {kState, kStateBytes, MemoryUse::kUpload, VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT},
      {kPatchInfo, patch_info.size() * f, MemoryUse::kDevice, 0},
      {kEntryMean, entry_mean.size() * f, MemoryUse::kDevice, 0},
      {kEntryModes, entry_modes.size() * f, MemoryUse::kDevice, 0},
      {kEntryInfo, entry_info.size() * f, MemoryUse::kDevice, 0},
      {kOwnerOffset, owner_offset.size() * f, MemoryUse::kDevice, 0},
      {kOwnerEntry, owner_entry.size() * f, MemoryUse::kDevice, 0},
      {kPairInfo, pair_info.size() * f, MemoryUse::kDevice, 0},
      {kPairShared, pair_shared.size() * f, MemoryUse::kDevice, 0},
      {kBlockRow, block_row.size() * f, MemoryUse::kDevice, 0},
      {kBlockCol, block_col.size() * f, MemoryUse::kDevice, 0},
      {kSampleInfo, sample_info.size() * f, MemoryUse::kDevice, 0},
      {kSampleData, sample_data.size() * f, MemoryUse::kDevice, 0},
      {kSampleTarget, VkDeviceSize(im.S) * sizeof(GpuTarget), MemoryUse::kUpload, 0},
      {kInvVariance, inv_variance.size() * f, MemoryUse::kDevice, 0},
      {kParams, 2ull * K * im.PS * f, MemoryUse::kDevice, 0},
      {kBlocks, VkDeviceSize(K + 2 * im.P) * N * N * f, MemoryUse::kDevice, 0},
      {kGradient, VkDeviceSize(K) * N * f, MemoryUse::kDevice, 0},
      {kCg, 6ull * K * N * f, MemoryUse::kDevice, 0},
      {kMinv, VkDeviceSize(K) * N * N * f, MemoryUse::kDevice, 0},
      {kFace, VkDeviceSize(V) * 32, MemoryUse::kDevice, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT},
      {kTriangles, tri.size() * f, MemoryUse::kDevice, 0},
      {kXs, 2ull * im.E * 3 * f, MemoryUse::kDevice, 0},
      {kVertexMean, 2ull * V * 16, MemoryUse::kDevice, 0},
      {kVertexTriOffset, vt_offset.size() * f, MemoryUse::kDevice, 0},
      {kVertexTri, vt.size() * f, MemoryUse::kDevice, 0},
  };
  for (const Alloc& al : allocs)
    if (auto st = a.make_buffer(al.b, al.bytes, al.use, al.extra); !st) return fail(st.error());
  std::memset(im.buffers[kState].mapped(), 0, kStateBytes);
  {  // constraints and partials start with room for 1024 constraints
    im.constraint_capacity = 1024;
    if (auto st = a.make_buffer(kConstraints, VkDeviceSize(1024) * sizeof(GpuConstraint), MemoryUse::kUpload); !st)
      return fail(st.error());
    if (auto st = a.make_buffer(kPartials, VkDeviceSize(im.partial_count()) * 4, MemoryUse::kDevice); !st)
      return fail(st.error());
    im.terms_capacity = (K + 1) + 2 * 2048;
    if (auto st = a.make_buffer(kTerms, VkDeviceSize(im.terms_capacity) * 4, MemoryUse::kUpload); !st)
      return fail(st.error());
  }
  Status up = Ok{};
  auto put = [&](Binding b, const auto& v) {
    if (up) up = a.upload_vector(b, v);
  };
  VkCommandPoolCreateInfo pci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pci.queueFamilyIndex = context->queue_family();
  if (auto st = check(vkCreateCommandPool(context->device(), &pci, nullptr, &im.pool), "vkCreateCommandPool"); !st)
    return fail(st.error());
  VkCommandBuffer cmds[8];
  VkCommandBufferAllocateInfo cai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  cai.commandPool = im.pool;
  cai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  cai.commandBufferCount = 8;
  if (auto st = check(vkAllocateCommandBuffers(context->device(), &cai, cmds), "vkAllocateCommandBuffers"); !st)
    return fail(st.error());
  im.first.cmd = cmds[0];
  im.energy_cmd = cmds[1];
  im.assemble_cmd = cmds[2];
  im.pcg_cmd = cmds[3];
  im.util_cmd = cmds[4];
  im.more.cmd = cmds[5];
  im.finish.cmd = cmds[6];
  im.show_cmd = cmds[7];
  VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
  if (auto st = check(vkCreateFence(context->device(), &fci, nullptr, &im.fence), "vkCreateFence"); !st)
    return fail(st.error());
  put(kPatchInfo, patch_info);
  put(kEntryMean, entry_mean);
  put(kEntryModes, entry_modes);
  put(kEntryInfo, entry_info);
  put(kOwnerOffset, owner_offset);
  put(kOwnerEntry, owner_entry);
  put(kPairInfo, pair_info);
  put(kPairShared, pair_shared);
  put(kBlockRow, block_row);
  put(kBlockCol, block_col);
  put(kSampleInfo, sample_info);
  put(kSampleData, sample_data);
  put(kInvVariance, inv_variance);
  put(kTriangles, tri);
  put(kVertexTriOffset, vt_offset);
  put(kVertexTri, vt);
  if (!up) return fail(up.error());
  s->face_ = std::move(im.buffers[kFace]);  // the solver hands this one out; the binding keeps pointing at it
  std::vector<float> rest;
  a.pack_params(rest_params(model), &rest);
  auto rp = context->create_buffer(rest.size() * 4, VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                   MemoryUse::kDevice);
  if (!rp) return fail(rp.error());
  im.rest_params = std::move(*rp);
  if (auto st = a.upload(im.rest_params, 0, rest.data(), rest.size() * 4); !st) return fail(st.error());
  if (auto st = s->reset_to_rest(); !st) return fail(st.error());
  return s;
}

Status VulkanSolver::model_changed(const Model& model) {
  Impl& im = *impl_;
  if (&model != im.model) return fail("vulkan solver: model_changed with a model other than its own");
  std::vector<float> entry_mean;
  entry_mean.reserve(size_t(im.E) * 4);
  for (const Patch& p : model.patches)
    for (size_t i = 0; i < p.vertices.size(); ++i)
      entry_mean.insert(entry_mean.end(), {float(p.mean(i, 0)), float(p.mean(i, 1)), float(p.mean(i, 2)), float(p.weight[i])});
  if (entry_mean.size() != size_t(im.E) * 4) return fail("vulkan solver: the model's patches changed shape");
  VulkanSolverAccess a{*this};
  return a.upload(im.buffers[kEntryMean], 0, entry_mean.data(), entry_mean.size() * 4);
}

Status VulkanSolver::reset_to_rest() {
  VulkanSolverAccess a{*this};
  Impl& im = *impl_;
  auto c = a.begin_util();
  if (!c) return fail(c.error());
  const VkDeviceSize bytes = VkDeviceSize(im.K) * im.PS * 4;
  const VkBufferCopy regions[2] = {{0, 0, bytes}, {0, bytes, bytes}};  // both slots: cur does not matter
  vkCmdCopyBuffer(*c, im.rest_params.handle(), im.buffers[kParams].handle(), 2, regions);
  vkEndCommandBuffer(*c);
  if (auto st = a.submit(*c); !st) return st;
  im.params_cache = rest_params(*im.model);
  im.params_known = true;
  return Ok{};
}

Status VulkanSolver::show(const std::vector<PatchParams>& params) {
  if (auto st = set_params(params); !st) return st;
  Impl& im = *impl_;
  VulkanSolverAccess a{*this};
  if (!im.aux_recorded)
    if (auto st = a.record_aux(); !st) return st;
  return a.submit(im.show_cmd);
}

Status VulkanSolver::set_params(const std::vector<PatchParams>& params) {
  Impl& im = *impl_;
  if (params.size() != im.K) return fail("vulkan solver: parameters do not match the model's patches");
  for (const auto& p : params)
    if (p.alpha.size() != int(im.M) || !p.R.allFinite() || !p.t.allFinite() || !p.alpha.allFinite())
      return fail("vulkan solver: parameters have the wrong size or NaN/Inf");
  VulkanSolverAccess a{*this};
  std::vector<float> packed;
  a.pack_params(params, &packed);
  packed.insert(packed.end(), packed.begin(), packed.end());  // both slots
  if (auto st = a.upload(im.buffers[kParams], 0, packed.data(), packed.size() * 4); !st) return st;
  traffic_.h2d_bytes += packed.size() * 4;
  im.params_cache = params;
  im.params_known = true;
  return Ok{};
}

Result<std::vector<PatchParams>> VulkanSolver::read_params() {
  Impl& im = *impl_;
  VulkanSolverAccess a{*this};
  const uint32_t cur = a.state().cur;
  std::vector<float> q(size_t(im.K) * im.PS);
  if (auto st = a.download(im.buffers[kParams], VkDeviceSize(cur) * q.size() * 4, q.data(), q.size() * 4); !st)
    return fail(st.error());
  traffic_.d2h_bytes += q.size() * 4;
  std::vector<PatchParams> out(im.K);
  for (uint32_t k = 0; k < im.K; ++k) {
    const float* p = q.data() + size_t(k) * im.PS;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) out[k].R(r, c) = p[3 * r + c];
    out[k].t = Vec3(p[9], p[10], p[11]);
    out[k].alpha.resize(im.M);
    for (uint32_t m = 0; m < im.M; ++m) out[k].alpha[m] = p[12 + m];
  }
  im.params_cache = out;
  im.params_known = true;
  return out;
}

Result<std::vector<Vec3>> VulkanSolver::read_face(std::vector<Vec3>* normals) {
  Impl& im = *impl_;
  VulkanSolverAccess a{*this};
  std::vector<float> f(size_t(im.V) * 8);
  if (auto st = a.download(face_, 0, f.data(), f.size() * 4); !st) return fail(st.error());
  std::vector<Vec3> X(im.V);
  if (normals) normals->resize(im.V);
  for (uint32_t v = 0; v < im.V; ++v) {
    X[v] = Vec3(f[8 * v], f[8 * v + 1], f[8 * v + 2]);
    if (normals) (*normals)[v] = Vec3(f[8 * v + 4], f[8 * v + 5], f[8 * v + 6]);
  }
  return X;
}

Result<SolveReport> VulkanSolver::solve_resident(const BoneState& bones, const ConstraintSet& constraints,
                                                 const SolveOptions& options) {
  Impl& im = *impl_;
  if (auto st = validate_constraints(*im.model, bones, constraints); !st) return fail(st.error());
  VulkanSolverAccess a{*this};
  traffic_ = {};
  if (auto st = a.upload_problem(bones, constraints, options, &traffic_.h2d_bytes); !st) return fail(st.error());
  if (!im.chunks_recorded)
    if (auto st = a.record_solve(); !st) return fail(st.error());
  // Room for rejected steps: the cap, plus 10.
  const int max_steps = std::max(options.max_iterations, 1) + 10;
  std::vector<Impl::Chunk*> ran = {&im.first};
  if (auto st = a.submit(im.first.cmd); !st) return fail(st.error());
  int steps = kFirstSteps;
  auto done = [&] { return static_cast<const GpuState*>(im.buffers[kState].mapped())->done != 0; };
  while (!done() && steps < max_steps) {
    traffic_.d2h_bytes += 4;  // the done flag
    if (auto st = a.submit(im.more.cmd); !st) return fail(st.error());
    ran.push_back(&im.more);
    steps += kMoreSteps;
  }
  if (!done()) {  // the step cap stopped it: blend what it has
    if (auto st = a.submit(im.finish.cmd); !st) return fail(st.error());
    ran.push_back(&im.finish);
  }
  const GpuState g = a.state();
  traffic_.d2h_bytes += kReportBytes;
  traffic_.dispatches_recorded = 0;
  for (const Impl::Chunk* c : ran) traffic_.dispatches_recorded += c->dispatches;
  traffic_.dispatches_run = kPreamble + 2 * int(g.gn_iterations) + 6 * int(g.steps) + 2;
  im.params_known = false;
  kernel_times_.clear();
  if (im.options.profile) {
    const double period = context_->properties().limits.timestampPeriod * 1e-6;  // ms per tick
    // Per kernel: the dispatches that ran and their time; the empty dispatches of the steps
    // after the device stopped are summed as "idle" (their cost is real too).
    std::vector<KernelTime> times(kKernelCount + 1);
    for (int k = 0; k < kKernelCount; ++k) times[k].kernel = kKernelNames[k];
    times[kKernelCount].kernel = "idle";
    int step = 0;  // global step index of the dispatches below
    for (const Impl::Chunk* c : ran) {
      std::vector<uint64_t> ts(c->timed.size() + 1);
      if (auto st = check(vkGetQueryPoolResults(context_->device(), c->queries, 0, uint32_t(ts.size()), ts.size() * 8,
                                                ts.data(), 8, VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
                          "vkGetQueryPoolResults");
          !st)
        return fail(st.error());
      const size_t start = c == &im.first ? kPreamble : 0;
      for (size_t i = 0; i < c->timed.size(); ++i) {
        const Kernel k = c->timed[i];
        const bool in_steps = i >= start && i < c->timed.size() - 2;
        const int s = step + int(i - start) / kStepDispatches;
        const bool blend = k == kBlend || k == kNormals;
        const bool live = in_steps ? s < int(g.steps) : !blend || (c == ran.back());
        const bool assembly = k == kDiag || k == kPairs;
        const bool counted = live && !(assembly && times[k].dispatches >= int(g.gn_iterations));
        KernelTime& t = live ? times[k] : times[kKernelCount];
        t.dispatches += counted ? 1 : 0;
        t.ms += (ts[i + 1] - ts[i]) * period;
      }
      step += int(c->timed.size() - start - 2) / kStepDispatches;
    }
    for (auto& t : times)
      if (t.dispatches || t.ms > 0) kernel_times_.push_back(t);
  }
  SolveReport rep;
  rep.initial_energy = g.e_initial;
  rep.final_energy = g.e_current;
  rep.gn_iterations = int(g.gn_iterations);
  rep.pcg_iterations = int(g.pcg_iterations);
  rep.unknowns = int(im.K * im.N);
  const EnergyWeights& w = constraints.weights;
  uint64_t rows = (w.overlap > 0 ? im.overlap_rows : 0) + (w.anatomy > 0 ? 3ull * im.S : 0) +
                  (w.tikhonov > 0 ? uint64_t(im.K) * im.M : 0);
  if (w.position > 0)
    for (const auto& t : constraints.positions) rows += 3ull * im.owner_of[t.vertex].size();
  if (w.projection > 0)
    for (const auto& t : constraints.projections) rows += 2ull * im.owner_of[t.vertex].size();
  rep.residuals = int(rows);
  rep.h2d_bytes = traffic_.h2d_bytes;
  rep.d2h_bytes = traffic_.d2h_bytes;
  rep.dispatches = traffic_.dispatches_run;
  return rep;
}

Result<SolveReport> VulkanSolver::solve(const Model& model, const BoneState& bones, const ConstraintSet& constraints,
                                        std::vector<PatchParams>* params, const SolveOptions& options) {
  Impl& im = *impl_;
  if (model.patches.size() != im.K || model.mean_face.size() != im.V || model.modes != int(im.M))
    return fail("vulkan solver: solve called with a model other than the one it was created for");
  if (params->size() != im.K) return fail("solve: parameters do not match the model's patches");
  uint64_t up = 0;
  bool same = im.params_known && im.params_cache.size() == params->size();
  for (size_t k = 0; same && k < params->size(); ++k)
    same = im.params_cache[k].R == (*params)[k].R && im.params_cache[k].t == (*params)[k].t &&
           im.params_cache[k].alpha == (*params)[k].alpha;
  if (!same) {
    if (auto st = set_params(*params); !st) return fail(st.error());
    up = traffic_.h2d_bytes;
  }
  auto rep = solve_resident(bones, constraints, options);
  if (!rep) return rep;
  auto out = read_params();
  if (!out) return fail(out.error());
  *params = std::move(*out);
  traffic_.h2d_bytes += up;
  rep->h2d_bytes = traffic_.h2d_bytes;
  rep->d2h_bytes = traffic_.d2h_bytes;
  return rep;
}

Result<VulkanSolver::NormalEquations> VulkanSolver::assemble(const BoneState& bones, const ConstraintSet& constraints) {
  Impl& im = *impl_;
  VulkanSolverAccess a{*this};
  if (auto st = a.stage(bones, constraints); !st) return fail(st.error());  // predictions and vertex means
  if (auto st = a.submit(im.assemble_cmd); !st) return fail(st.error());
  const uint32_t N = im.N, NN = N * N;
  std::vector<float> blocks(size_t(im.K + 2 * im.P) * NN), g(size_t(im.K) * N);
  std::vector<uint32_t> block_row(im.K + 1), block_col;
  if (auto st = a.download(im.buffers[kBlocks], 0, blocks.data(), blocks.size() * 4); !st) return fail(st.error());
  if (auto st = a.download(im.buffers[kGradient], 0, g.data(), g.size() * 4); !st) return fail(st.error());
  if (auto st = a.download(im.buffers[kBlockRow], 0, block_row.data(), block_row.size() * 4); !st)
    return fail(st.error());
  block_col.resize(2 * size_t(block_row[im.K]));
  if (auto st = a.download(im.buffers[kBlockCol], 0, block_col.data(), block_col.size() * 4); !st)
    return fail(st.error());
  NormalEquations ne;
  ne.H.n = int(N);
  ne.H.cols.resize(im.K);
  ne.H.blocks.resize(im.K);
  for (uint32_t k = 0; k < im.K; ++k)
    for (uint32_t b = block_row[k]; b < block_row[k + 1]; ++b) {
      ne.H.cols[k].push_back(int(block_col[2 * b]));
      Eigen::MatrixXd B(N, N);
      for (uint32_t r = 0; r < N; ++r)
        for (uint32_t c = 0; c < N; ++c) B(r, c) = blocks[size_t(block_col[2 * b + 1]) * NN + r * N + c];
      ne.H.blocks[k].push_back(B);
    }
  ne.g = Eigen::Map<Eigen::VectorXf>(g.data(), g.size()).cast<double>();
  return ne;
}

Result<Eigen::VectorXd> VulkanSolver::pcg(double mu, int iterations, double tolerance, int* used) {
  Impl& im = *impl_;
  VulkanSolverAccess a{*this};
  if (!im.aux_recorded)
    if (auto st = a.record_aux(); !st) return fail(st.error());
  auto* p = static_cast<GpuSolveParams*>(im.buffers[kSolveParams].mapped());
  p->max_pcg = uint32_t(iterations);
  p->pcg_tol = float(tolerance);
  auto* g = static_cast<GpuState*>(im.buffers[kState].mapped());
  g->done = 0;
  g->mu = float(mu);
  g->pcg_iterations = 0;
  if (auto st = a.submit(im.pcg_cmd); !st) return fail(st.error());
  if (used) *used = int(a.state().pcg_iterations);
  std::vector<float> x(size_t(im.K) * im.N);
  if (auto st = a.download(im.buffers[kCg], 0, x.data(), x.size() * 4); !st) return fail(st.error());
  return Eigen::VectorXd(Eigen::Map<Eigen::VectorXf>(x.data(), x.size()).cast<double>());
}

Result<double> VulkanSolver::energy(const BoneState& bones, const ConstraintSet& constraints) {
  VulkanSolverAccess a{*this};
  if (auto st = a.stage(bones, constraints); !st) return fail(st.error());
  return double(a.state().e_initial);
}

}  // namespace facesculpt
