#include "solver_backend.h"

#include <utility>

#include "solver/gauss_newton.h"

namespace facesculpt {
namespace {

Status check_name(const std::string& backend) {
  if (backend == "vulkan" || backend == "cpu") return Ok{};
  return fail("unknown backend '" + backend + "' (" + solver_backend_names() + ")");
}

// The CPU reference, standing in for vulkan when `why` is not empty.
SolverBackend cpu_backend(const std::string& why) {
  SolverBackend b;
  b.solver = std::make_unique<GaussNewtonSolver>();
  b.name = b.description = "cpu";
  if (!why.empty()) b.fallback_note = "vulkan unavailable (" + why + "); using the cpu backend";
  return b;
}

#if FACESCULPT_HAVE_VULKAN
// The Vulkan solver on `context`, or the CPU reference with the reason it could not be made.
SolverBackend vulkan_backend(const Model& model, VulkanContext* context) {
  auto vs = VulkanSolver::create(context, model);
  if (!vs) return cpu_backend(vs.error());
  SolverBackend b;
  b.vulkan = vs->get();
  b.solver = std::move(*vs);
  b.name = "vulkan";
  b.description = "vulkan (" + context->device_name() + ")";
  return b;
}
#endif

}  // namespace

const char* solver_backend_names() { return "vulkan or cpu"; }

Result<SolverBackend> make_solver_backend(const Model& model, const std::string& backend, const std::string& device,
                                          bool validation) {
  if (auto st = check_name(backend); !st) return fail(st.error());
  if (backend == "cpu") return cpu_backend("");
#if FACESCULPT_HAVE_VULKAN
  ContextOptions co;
  co.device = device;
  co.validation = validation;
  auto ctx = VulkanContext::create(co);
  if (!ctx) return cpu_backend(ctx.error());
  SolverBackend b = vulkan_backend(model, ctx->get());
  if (b.vulkan) b.context = std::move(*ctx);
  return b;
#else
  (void)model, (void)device, (void)validation;
  return cpu_backend("this build has no Vulkan backend");
#endif
}

Result<SolverBackend> make_solver_backend(const Model& model, const std::string& backend, VulkanContext* context) {
  if (auto st = check_name(backend); !st) return fail(st.error());
  if (backend == "cpu") return cpu_backend("");
#if FACESCULPT_HAVE_VULKAN
  if (!context) return cpu_backend("no Vulkan context");
  return vulkan_backend(model, context);
#else
  (void)model, (void)context;
  return cpu_backend("this build has no Vulkan backend");
#endif
}

}  // namespace facesculpt
