#include "vulkan_solver.h"

#include <algorithm>
#include <cstddef>
#include <cstring>

#include "command_program.h"
#include "device_layout.h"
#include "shader_interface.h"
#include "solve_inputs.h"
#include "solver/gauss_newton.h"
#include "solver_kernels.h"
#include "vulkan/command_pool.h"
#include "vulkan/transfer.h"

namespace facesculpt {
namespace {

// What a solve reads back at its end: the State's first 8 words (energies, counts, the last
// PCG's residual, steps, how the PCG calls ended, the slot).
constexpr VkDeviceSize kReportBytes = offsetof(gpu::State, done);
static_assert(kReportBytes == 32);
// Room for this many constraints (and twice as many terms) before the buffers first grow.
constexpr uint32_t kInitialConstraints = 1024;

HostTraffic since(const HostTraffic& now, const HostTraffic& start) {
  return {now.h2d_bytes - start.h2d_bytes, now.d2h_bytes - start.d2h_bytes};
}

}  // namespace

VulkanSolver::VulkanSolver() = default;

VulkanSolver::~VulkanSolver() {
  commands_.reset();  // waits for a submission still running, before its buffers go
}

Result<std::unique_ptr<VulkanSolver>> VulkanSolver::create(VulkanContext* context, const Model& model,
                                                           const VulkanSolverOptions& options) {
  if (!context) return fail("vulkan solver: no context");
  auto layout = make_device_layout(model);
  if (!layout) return layout;
  std::unique_ptr<VulkanSolver> s(new VulkanSolver());
  s->context_ = context;
  s->model_ = &model;
  s->options_ = options;
  s->layout_ = std::make_unique<DeviceLayout>(std::move(*layout));
  s->uploaded_ = std::make_unique<UploadedInputs>();
  auto kernels = create_solver_kernels(context, *s->layout_, options.lanes);
  if (!kernels) return kernels;
  s->kernels_ = std::make_unique<SolverKernels>(std::move(*kernels));
  auto commands = CommandPool::create(context);
  if (!commands) return commands;
  s->commands_ = std::move(*commands);
  auto transfer = Transfer::create(s->commands_.get());
  if (!transfer) return transfer;
  s->transfer_ = std::move(*transfer);
  if (auto st = s->create_buffers(); !st) return st;
  auto program = CommandProgram::create(s->commands_.get(), s->transfer_.get(), s->kernels_.get(),
                                        &s->buffers_[gpu::kBindingState], *s->layout_, options.profile);
  if (!program) return program;
  s->program_ = std::move(*program);
  if (auto st = s->upload_model(); !st) return st;
  if (context->properties().deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU)
    if (auto st = s->calibrate_pcg(); !st) return st;
  if (auto st = s->reset_to_rest(); !st) return st;
  return s;
}

// Each pcg kernel runs iterations on the model's own structure (the loops' trip counts do not
// depend on the values: whatever the buffers hold) until max_pcg or until the driver ends its
// loop, and the slice is set a few iterations below where it ended (the loops run in full
// whatever the values: the joint kernel's factorization of the corner too, kPcgCalibrate), and
// 10% below for the joint kernel, whose corner may also be factored twice (the fallback).
Status VulkanSolver::calibrate_pcg() {
  constexpr uint32_t kCap = 1u << 16;
  for (bool bones : {false, true}) {
    if (bones && !(layout_->NB > 0 && solves_bones())) continue;
    gpu::SolveSettings settings{};
    settings.max_pcg = kCap;
    if (auto st = transfer_->write(buffers_[gpu::kBindingSettings], 0, &settings, sizeof(settings)); !st) return st;
    const gpu::State zero{};
    if (auto st = transfer_->write(buffers_[gpu::kBindingState], 0, &zero, sizeof(zero)); !st) return st;
    const float header[4] = {bones ? 1.f : 0.f, 0, 0, 0};  // bones_active() for the joint kernel only
    if (auto st = transfer_->upload(buffers_[gpu::kBindingBones], 0, header, sizeof(header)); !st) return st;
    if (auto st = program_->run_pcg_calibration(bones); !st) return st;
    uint32_t ran = 0;
    if (auto st = transfer_->read(buffers_[gpu::kBindingState], offsetof(gpu::State, pcg_call_iterations), &ran, 4);
        !st)
      return st;
    if (ran >= kCap) continue;  // no loop budget
    const uint32_t slice = bones ? uint32_t(0.9 * ran) : ran;
    if (slice < 4)
      return fail("vulkan solver: this device ends the PCG's loop after " + std::to_string(ran) +
                  " iterations; too few to solve on");
    kernels_->pcg_slice[bones] = slice - 2;
  }
  const float header[4] = {0, 0, 0, 0};
  return transfer_->upload(buffers_[gpu::kBindingBones], 0, header, sizeof(header));
}

// A storage buffer (also a copy source and destination, and a texel buffer where a view of it
// is one) at `binding`, bound in the set.
Status VulkanSolver::make_buffer(uint32_t binding, VkDeviceSize bytes, MemoryUse use, VkBufferUsageFlags extra) {
  for (const TexelView& v : texel_views())
    if (v.buffer == binding)
      extra |= v.storage ? VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT : VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT;
  auto buf = context_->create_buffer(
      bytes,
      VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | extra,
      use);
  if (!buf) return buf;
  buffers_[binding] = std::move(*buf);
  kernels_->set->bind(binding, buffers_[binding].handle());
  return Ok{};
}

namespace {

// The layout's arrays that stay as uploaded: binding, bytes.
struct StaticArray {
  uint32_t binding;
  const void* data;
  VkDeviceSize bytes;
};

std::vector<StaticArray> static_arrays(const DeviceLayout& L) {
  auto of = [](uint32_t b, const auto& v) { return StaticArray{b, v.data(), v.size() * sizeof(v[0])}; };
  using namespace gpu;
  return {of(kBindingPatchInfo, L.patch_info),
          of(kBindingEntryMean, L.entry_mean),
          of(kBindingEntryModes, L.entry_modes),
          of(kBindingEntryInfo, L.entry_info),
          of(kBindingOwnerOffset, L.owner_offset),
          of(kBindingOwnerEntry, L.owner_entry),
          of(kBindingPairInfo, L.pair_info),
          of(kBindingPairShared, L.pair_shared),
          of(kBindingBlockRow, L.block_row),
          of(kBindingBlockCol, L.block_col),
          of(kBindingSampleInfo, L.sample_info),
          of(kBindingSampleData, L.sample_data),
          of(kBindingInvVariance, L.inv_variance),
          of(kBindingTriangles, L.triangles),
          of(kBindingVertexTriOffset, L.vertex_tri_offset),
          of(kBindingVertexTri, L.vertex_tri),
          of(kBindingMoments, L.overlap_moments)};
}

}  // namespace

// Every binding's buffer: the static arrays device-local, then what the kernels write or the
// host writes per solve (shapes in common.glsl).
Status VulkanSolver::create_buffers() {
  const DeviceLayout& L = *layout_;
  const VkDeviceSize f = 4, K = L.K, N = L.N;
  using namespace gpu;
  buffers_.resize(kBindingCount);
  for (const StaticArray& a : static_arrays(L))
    if (auto st = make_buffer(a.binding, a.bytes, MemoryUse::kDevice); !st) return st;
  struct Alloc {
    uint32_t binding;
    VkDeviceSize bytes;
    MemoryUse use;
    VkBufferUsageFlags extra;
  };
  const Alloc allocs[] = {
      {kBindingSettings, sizeof(SolveSettings), MemoryUse::kUpload, 0},
      {kBindingState, sizeof(State), MemoryUse::kUpload, VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT},
      {kBindingSampleTarget, VkDeviceSize(L.S) * sizeof(BoneTarget), MemoryUse::kUpload, 0},
      // two slots (current, trial) of the patches' parameters, then two of the bone coefficients
      {kBindingParams, (2 * K * L.PS + 2 * VkDeviceSize(L.NB)) * f, MemoryUse::kDevice, 0},
      // H's K + 2P blocks, then K spare ones: the diagonal overlap parts (assemble_pairs.comp)
      {kBindingBlocks, (2 * K + 2 * VkDeviceSize(L.P)) * N * L.NP * f, MemoryUse::kDevice, 0},
      {kBindingGradient, K * N * f, MemoryUse::kDevice, 0},
      {kBindingCg, (6 * K * L.NP + 3 * VkDeviceSize(L.NB)) * f, MemoryUse::kDevice,
       0},  // x, r, z, p, q, damping; the bones' step (x), r, p
      {kBindingMinv, K * N * L.NP * f, MemoryUse::kDevice, 0},
      {kBindingPartials, VkDeviceSize(L.partial_count()) * f, MemoryUse::kDevice, 0},
      {kBindingConstraints, VkDeviceSize(kInitialConstraints) * sizeof(Constraint), MemoryUse::kUpload, 0},
      {kBindingFace, VkDeviceSize(L.V) * 32, MemoryUse::kDevice, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT},
      {kBindingTerms, (K + 1 + 2 * 2 * kInitialConstraints) * f, MemoryUse::kUpload, 0},
      {kBindingXs, 2 * VkDeviceSize(L.E) * 3 * f, MemoryUse::kDevice, 0},
      {kBindingVertexMean, 2 * VkDeviceSize(L.V) * 16, MemoryUse::kDevice, 0},
      {kBindingBones, VkDeviceSize(std::max(L.bone_floats(), 4u)) * f, MemoryUse::kDevice, 0},
  };
  for (const Alloc& a : allocs)
    if (auto st = make_buffer(a.binding, a.bytes, a.use, a.extra); !st) return st;
  for (const Buffer& b : buffers_)
    if (!b.handle()) return fail("vulkan solver: a binding has no buffer");  // a binding left out above
  // The views of buffers that keep their size (a view of a buffer that grows would need
  // making again).
  for (const TexelView& v : texel_views()) {
    auto view = context_->create_buffer_view(buffers_[v.buffer], v.format, v.storage);
    if (!view) return view;
    views_.push_back(std::move(*view));
    kernels_->set->bind(v.binding, views_.back().handle());
  }
  const State zero{};
  if (auto st = transfer_->write(buffers_[kBindingState], 0, &zero, sizeof(zero)); !st) return st;
  uploaded_->bone_inputs.assign(4, 0.0f);  // the header: no bone unknowns
  if (auto st = transfer_->upload(buffers_[kBindingBones], 0, uploaded_->bone_inputs.data(), 16); !st) return st;
  uploaded_->constraint_capacity = kInitialConstraints;
  uploaded_->terms_capacity = uint32_t(K + 1 + 2 * 2 * kInitialConstraints);
  auto rest = context_->create_buffer(K * L.PS * f, VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                      MemoryUse::kDevice);
  if (!rest) return rest;
  rest_params_ = std::move(*rest);
  return Ok{};
}

// The layout's static arrays and the rest parameters, once.
Status VulkanSolver::upload_model() {
  for (const StaticArray& a : static_arrays(*layout_))
    if (auto st = transfer_->upload(buffers_[a.binding], 0, a.data, a.bytes); !st) return st;
  const std::vector<float> rest = pack_params(*layout_, rest_params(*model_));
  return transfer_->upload(rest_params_, 0, rest.data(), rest.size() * 4);
}

bool VulkanSolver::in_flight() const { return program_->running(); }

Status VulkanSolver::idle() const {
  if (program_->running()) return fail("vulkan solver: a solve is in flight (poll or wait for it first)");
  return Ok{};
}

Status VulkanSolver::model_changed(const Model& model) {
  if (auto st = idle(); !st) return st;
  if (&model != model_) return fail("vulkan solver: model_changed with a model other than its own");
  std::vector<float> entry_mean = pack_entry_means(model);
  if (entry_mean.size() != size_t(layout_->E) * 4) return fail("vulkan solver: the model's patches changed shape");
  layout_->entry_mean = std::move(entry_mean);
  layout_->overlap_moments = overlap_moments(*layout_);  // they hold the means too
  const std::vector<float>& em = layout_->entry_mean;
  if (auto st = transfer_->upload(buffers_[gpu::kBindingEntryMean], 0, em.data(), em.size() * 4); !st) return st;
  const std::vector<float>& mo = layout_->overlap_moments;
  return transfer_->upload(buffers_[gpu::kBindingMoments], 0, mo.data(), mo.size() * 4);
}

Status VulkanSolver::reset_to_rest() {
  if (auto st = idle(); !st) return st;
  const VkDeviceSize bytes = VkDeviceSize(layout_->K) * layout_->PS * 4;
  const VkBufferCopy regions[2] = {{0, 0, bytes}, {0, bytes, bytes}};  // both slots: cur does not matter
  if (auto st = transfer_->copy(rest_params_, buffers_[gpu::kBindingParams], regions, 2); !st) return st;
  params_cache_ = rest_params(*model_);
  params_known_ = true;
  return Ok{};
}

Status VulkanSolver::show(const std::vector<PatchParams>& params) {
  if (auto st = set_params(params); !st) return st;
  return program_->run(CommandProgram::Stage::kShow);
}

Status VulkanSolver::set_params(const std::vector<PatchParams>& params) {
  if (auto st = idle(); !st) return st;
  if (params.size() != layout_->K) return fail("vulkan solver: parameters do not match the model's patches");
  for (const auto& p : params)
    if (p.alpha.size() != int(layout_->M) || !p.R.allFinite() || !p.t.allFinite() || !p.alpha.allFinite())
      return fail("vulkan solver: parameters have the wrong size or NaN/Inf");
  std::vector<float> packed = pack_params(*layout_, params);
  packed.insert(packed.end(), packed.begin(), packed.end());  // both slots
  if (auto st = transfer_->upload(buffers_[gpu::kBindingParams], 0, packed.data(), packed.size() * 4); !st) return st;
  params_cache_ = params;
  params_known_ = true;
  return Ok{};
}

Result<std::vector<PatchParams>> VulkanSolver::read_params() {
  if (auto st = idle(); !st) return st;
  uint32_t cur = 0;
  if (auto st = transfer_->read(buffers_[gpu::kBindingState], offsetof(gpu::State, cur), &cur, 4); !st) return st;
  std::vector<float> q(size_t(layout_->K) * layout_->PS);
  const VkDeviceSize bytes = q.size() * 4;
  if (auto st = transfer_->download(buffers_[gpu::kBindingParams], cur * bytes, q.data(), bytes); !st) return st;
  params_cache_ = unpack_params(*layout_, q.data());
  params_known_ = true;
  return params_cache_;
}

Result<std::vector<Vec3>> VulkanSolver::read_face(std::vector<Vec3>* normals) {
  if (auto st = idle(); !st) return st;
  const uint32_t V = layout_->V;
  std::vector<float> f(size_t(V) * 8);
  if (auto st = transfer_->download(buffers_[gpu::kBindingFace], 0, f.data(), f.size() * 4); !st) return st;
  std::vector<Vec3> X(V);
  if (normals) normals->resize(V);
  for (uint32_t v = 0; v < V; ++v) {
    X[v] = Vec3(f[8 * v], f[8 * v + 1], f[8 * v + 2]);
    if (normals) (*normals)[v] = Vec3(f[8 * v + 4], f[8 * v + 5], f[8 * v + 6]);
  }
  return X;
}

VkBuffer VulkanSolver::face_buffer() const { return buffers_[gpu::kBindingFace].handle(); }
VkDeviceSize VulkanSolver::face_buffer_size() const { return buffers_[gpu::kBindingFace].size(); }

// The constraint records and each patch's terms, only what changed; the buffers grow (and the
// recorded commands, which name them, are recorded again) when a solve brings more.
Status VulkanSolver::upload_constraints(const ConstraintSet& c) {
  UploadedInputs& up = *uploaded_;
  std::vector<gpu::Constraint> records = pack_constraints(c);
  const uint32_t C = uint32_t(records.size());
  if (C > up.constraint_capacity) {
    const uint32_t cap = std::max<uint32_t>(up.constraint_capacity * 2, C);
    if (auto st =
            make_buffer(gpu::kBindingConstraints, VkDeviceSize(cap) * sizeof(gpu::Constraint), MemoryUse::kUpload);
        !st)
      return st;
    up.constraint_capacity = cap;
    up.constraints.clear();
    program_->invalidate();
  }
  std::vector<uint32_t> terms = pack_terms(*layout_, records, c.weights);
  if (auto st = write_changed(std::move(records), &up.constraints, &buffers_[gpu::kBindingConstraints]); !st) return st;
  if (terms.size() > up.terms_capacity) {
    const uint32_t cap = std::max<uint32_t>(up.terms_capacity * 2, uint32_t(terms.size()));
    if (auto st = make_buffer(gpu::kBindingTerms, VkDeviceSize(cap) * 4, MemoryUse::kUpload); !st) return st;
    up.terms_capacity = cap;
    up.terms.clear();
    program_->invalidate();
  }
  return write_changed(std::move(terms), &up.terms, &buffers_[gpu::kBindingTerms]);
}

// With the bones as unknowns: their inputs (the released anchors read the parameters the solve
// starts from, read back first if this solver does not know them) and c0 in both slots of the
// coefficients; without, the header that says so (only when that changes).
Status VulkanSolver::upload_bones(const std::vector<Vec3>& points, const std::vector<Vec3>& directions,
                                  const ConstraintSet& c, const Eigen::VectorXd* coefficients) {
  const int C = c.bones.count();
  if (C > 0 && !params_known_)
    if (auto p = read_params(); !p) return p;
  if (auto st = write_changed(pack_bone_inputs(*layout_, *model_, points, directions, c, params_cache_),
                              &uploaded_->bone_inputs, &buffers_[gpu::kBindingBones]);
      !st)
    return st;
  if (C == 0) return Ok{};
  std::vector<float> c0(2 * size_t(C));
  const Eigen::VectorXd& from = coefficients ? *coefficients : c.bones.c0;
  if (from.size() != C) return fail("vulkan solver: bone coefficients of the wrong size");
  for (int i = 0; i < C; ++i) c0[i] = c0[C + i] = float(from[i]);
  const VkDeviceSize offset = 2 * VkDeviceSize(layout_->K) * layout_->PS * 4;
  return transfer_->upload(buffers_[gpu::kBindingParams], offset, c0.data(), c0.size() * 4);
}

// The settings, and the constraint records, terms, bone targets and bone inputs that changed.
Status VulkanSolver::upload_problem(const BoneState& bones, const ConstraintSet& c, const SolveOptions& opt,
                                    const Eigen::VectorXd* coefficients) {
  if (auto st = upload_constraints(c); !st) return st;
  std::vector<Vec3> points, directions;  // the samples' on the bones given: both uploads read them
  samples_on_bones(*model_, bones, &points, &directions);
  if (auto st = upload_bones(points, directions, c, coefficients); !st) return st;
  if (auto st = write_changed(pack_bone_targets(*layout_, *model_, points, directions, c), &uploaded_->targets,
                              &buffers_[gpu::kBindingSampleTarget]);
      !st)
    return st;
  const gpu::SolveSettings settings = pack_settings(c, opt, uint32_t(uploaded_->constraints.size()));
  return transfer_->write(buffers_[gpu::kBindingSettings], 0, &settings, sizeof(settings));
}

// The runs of `next` that differ from `*cache` (or lie beyond it) written to `dst`; `next`
// becomes the cache. A solve uploads only what changed; into a buffer the host cannot map,
// as one span from the first change to the last (one staged copy).
template <class T>
Status VulkanSolver::write_changed(std::vector<T> next, std::vector<T>* cache, Buffer* dst) {
  auto runs = changed_runs(next, *cache);
  if (!dst->host_visible() && runs.size() > 1) runs = {{runs.front().first, runs.back().second}};
  for (const auto& [begin, end] : runs)
    if (auto st = transfer_->upload(*dst, begin * sizeof(T), &next[begin], (end - begin) * sizeof(T)); !st) {
      cache->clear();  // the device's copy is unknown now: all of it goes next time
      return st;
    }
  *cache = std::move(next);
  return Ok{};
}

bool VulkanSolver::solves_bones() const { return layout_->NB <= gpu::kMaxBones; }

// validate_constraints, and bone unknowns only where the kernels take them.
Status VulkanSolver::validate(const BoneState& bones, const ConstraintSet& constraints) const {
  if (constraints.bones.count() > 0 && !solves_bones())
    return fail("vulkan: the model has " + std::to_string(layout_->NB) +
                " bone coefficients; the kernels take at most " + std::to_string(gpu::kMaxBones) +
                " as unknowns (the cpu backend takes any number)");
  return validate_constraints(*model_, bones, constraints);
}

Status VulkanSolver::submit(const BoneState& bones, const ConstraintSet& constraints, const SolveOptions& options) {
  if (auto st = idle(); !st) return st;
  if (auto st = validate(bones, constraints); !st) return st;
  if (auto st = validate_levenberg(options.levenberg); !st) return st;
  call_start_ = transfer_->tally();
  if (auto st = upload_problem(bones, constraints, options); !st) return st;
  // Room for rejected steps: the cap, plus the schedule's rejections in a row.
  const bool bones_unknown = constraints.bones.count() > 0;
  const int pcg_dispatches =
      int(kernels_->pcg_dispatches(bones_unknown, uint32_t(std::max(options.max_pcg_iterations, 1))));
  if (auto st = program_->start(std::max(options.max_iterations, 1) + std::max(options.levenberg.max_rejections, 0),
                                bones_unknown, pcg_dispatches);
      !st)
    return st;
  params_known_ = false;
  residuals_ = residual_rows(*layout_, constraints);
  return Ok{};
}

Result<std::optional<SolveReport>> VulkanSolver::poll() {
  auto over = program_->advance(false);
  if (!over) return over;
  if (!*over) return std::optional<SolveReport>();
  auto rep = finish();
  if (!rep) return rep;
  return std::optional<SolveReport>(std::move(*rep));
}

Result<std::optional<SolveReport>> VulkanSolver::poll_kept(bool block) {
  if (!block) return poll();
  auto rep = wait();
  if (!rep) return rep;
  return std::optional<SolveReport>(std::move(*rep));
}

Result<SolveReport> VulkanSolver::wait() {
  if (auto over = program_->advance(true); !over) return over;
  return finish();
}

// The report of the solve just over: its 32 bytes of State read back, the traffic measured.
Result<SolveReport> VulkanSolver::finish() {
  gpu::State g{};
  if (auto st = transfer_->read(buffers_[gpu::kBindingState], 0, &g, kReportBytes); !st) return st;
  const CommandProgram::Run& run = program_->last_run();
  std::vector<float> coefficients(run.bones ? layout_->NB : 0);
  if (run.bones) {  // the bones' coefficients the solve ended at, from the current slot
    const VkDeviceSize offset = (2 * VkDeviceSize(layout_->K) * layout_->PS + g.cur * layout_->NB) * 4;
    if (auto st =
            transfer_->download(buffers_[gpu::kBindingParams], offset, coefficients.data(), coefficients.size() * 4);
        !st)
      return st;
  }
  const HostTraffic moved = since(transfer_->tally(), call_start_);
  traffic_ = {moved.h2d_bytes, moved.d2h_bytes, run.dispatches_recorded, CommandProgram::dispatches_run(g, run.bones)};
  kernel_times_.clear();
  if (options_.profile) {
    auto times = program_->kernel_times(run, g);
    if (!times) return times;
    kernel_times_ = std::move(*times);
  }
  if (!std::isfinite(g.e_initial)) return fail(kNotFiniteAtStart);
  if (auto st = pcg_stopped_well(g); !st) return st;
  SolveReport rep;
  rep.initial_energy = g.e_initial;
  rep.final_energy = g.e_current;
  rep.gn_iterations = int(g.gn_iterations);
  rep.pcg_iterations = int(g.pcg_iterations);
  rep.pcg_residual = g.pcg_residual;
  rep.unknowns = int(layout_->K * layout_->N + coefficients.size());
  if (run.bones)
    rep.bone_coefficients = Eigen::Map<const Eigen::VectorXf>(coefficients.data(), coefficients.size()).cast<double>();
  rep.residuals = int(residuals_);
  rep.h2d_bytes = traffic_.h2d_bytes;
  rep.d2h_bytes = traffic_.d2h_bytes;
  rep.dispatches = traffic_.dispatches_run;
  return rep;
}

Result<SolveReport> VulkanSolver::solve_resident(const BoneState& bones, const ConstraintSet& constraints,
                                                 const SolveOptions& options) {
  if (auto st = submit(bones, constraints, options); !st) return st;
  return wait();
}

Result<SolveReport> VulkanSolver::solve(const Model& model, const BoneState& bones, const ConstraintSet& constraints,
                                        std::vector<PatchParams>* params, const SolveOptions& options) {
  const DeviceLayout& L = *layout_;
  if (model.patches.size() != L.K || model.mean_face.size() != L.V || model.modes != int(L.M))
    return fail("vulkan solver: solve called with a model other than the one it was created for");
  if (params->size() != L.K) return fail("solve: parameters do not match the model's patches");
  // Checked before the parameters go up: a refused solve leaves the device as it was.
  if (auto st = validate(bones, constraints); !st) return st;
  if (auto st = validate_levenberg(options.levenberg); !st) return st;
  const HostTraffic start = transfer_->tally();
  if (auto st = sync_params(*params); !st) return st;
  auto rep = solve_resident(bones, constraints, options);
  if (!rep) return rep;
  auto out = read_params();
  if (!out) return out;
  *params = std::move(*out);
  const HostTraffic moved = since(transfer_->tally(), start);
  traffic_.h2d_bytes = rep->h2d_bytes = moved.h2d_bytes;
  traffic_.d2h_bytes = rep->d2h_bytes = moved.d2h_bytes;
  return rep;
}

bool VulkanSolver::holds(const std::vector<PatchParams>& params) const {
  bool same = params_known_ && params_cache_.size() == params.size();
  for (size_t k = 0; same && k < params.size(); ++k)
    same = params_cache_[k].R == params[k].R && params_cache_[k].t == params[k].t &&
           params_cache_[k].alpha == params[k].alpha;
  return same;
}

Status VulkanSolver::sync_params(const std::vector<PatchParams>& params) {
  return holds(params) ? Status(Ok{}) : set_params(params);
}

Status VulkanSolver::keep(const std::vector<PatchParams>& params) {
  if (auto st = idle(); !st) return st;
  return holds(params) ? Status(Ok{}) : show(params);
}

// For the test hooks: the problem uploaded, then the start of a solve (energy, predictions,
// vertex means) and the blend at the current parameters.
Status VulkanSolver::stage(const BoneState& bones, const ConstraintSet& constraints,
                           const Eigen::VectorXd* coefficients) {
  if (auto st = idle(); !st) return st;
  if (auto st = validate(bones, constraints); !st) return st;
  if (auto st = upload_problem(bones, constraints, SolveOptions(), coefficients); !st) return st;
  return program_->run(CommandProgram::Stage::kEnergy);
}

}  // namespace facesculpt
