// The choice of solver backend, made one way for the CLI and the studio: "vulkan" uses the
// Vulkan compute solver when a device takes it and otherwise falls back to the CPU reference,
// saying why; "cpu" is the CPU reference. A build without Vulkan (FACESCULPT_HAVE_VULKAN=0)
// always gives the CPU reference, with a note when vulkan was asked for.
//
//   auto b = make_solver_backend(editor.model(), args->get("backend"), args->get("device"));
//   if (!b) return error(b.error());                      // only a backend name not known
//   if (!b->fallback_note.empty() && !quiet) warn(b->fallback_note);
//   editor.set_solver(b->solver.get());
#pragma once

#include <memory>
#include <string>

#include "model/model.h"
#include "result.h"
#include "solver/solver.h"

#if FACESCULPT_HAVE_VULKAN
#include "vulkan/vulkan_context.h"
#include "vulkan_solver.h"
#endif

namespace facesculpt {

class VulkanContext;  // complete only in builds with Vulkan
class VulkanSolver;

struct SolverBackend {
#if FACESCULPT_HAVE_VULKAN
  // The context this backend made, or null (cpu, or a context the caller owns). Declared
  // before `solver` so that it is destroyed after it.
  std::unique_ptr<VulkanContext> context;
#endif
  std::unique_ptr<Solver> solver;  // never null
  // The Vulkan solver (solver.get()) for what only it offers (solve_resident, face_buffer,
  // show), or null on the CPU reference; always null in a build without Vulkan.
  VulkanSolver* vulkan = nullptr;
  std::string name;           // "cpu" or "vulkan": for reports and sessions
  std::string description;    // "cpu", or "vulkan (" + the device's name + ")"
  std::string fallback_note;  // why vulkan was asked for and not used; empty otherwise
};

// The backend names make_solver_backend accepts, for help texts: "vulkan or cpu".
const char* solver_backend_names();

// A backend for `model`, which must outlive it (the Vulkan solver keeps the model's data on
// the device: pass the model the solver will solve, e.g. editor.model()). `backend` is
// "vulkan" or "cpu"; anything else is the only error. With "vulkan", the backend makes its
// own context on `device` (an index or part of a device name; "" for the best, or
// $FACESCULPT_DEVICE), with the Khronos validation layer when `validation`.
Result<SolverBackend> make_solver_backend(const Model& model, const std::string& backend,
                                          const std::string& device = "", bool validation = false);

// The same on a context the caller made and keeps (the studio's, with its window's
// extensions), which must outlive the backend; the backend's `context` stays null. A null
// `context` with "vulkan" falls back to the CPU reference with a note.
Result<SolverBackend> make_solver_backend(const Model& model, const std::string& backend, VulkanContext* context);

}  // namespace facesculpt
