// Uses only the installed headers: loads a model, drags the nose tip 5 mm forward with the CPU
// reference, and checks that it moved. Exit 0 on success.
#include <cstdio>

#include "editor/editor.h"
#include "model/model_io.h"
#include "solver/gauss_newton.h"
#if CONSUMER_HAVE_VULKAN
#include "vulkan_solver.h"  // a package built with Vulkan installs the backend's header too
#endif

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  auto model = facesculpt::load_model(argv[1]);
  if (!model) return std::fprintf(stderr, "consumer: %s\n", model.error().c_str()), 1;
  facesculpt::Editor editor(std::move(*model));
  facesculpt::GaussNewtonSolver cpu;
  editor.set_solver(&cpu);
  const int v = editor.model().landmarks.at("nose_tip");
  const facesculpt::Vec3 target = editor.face()[v] + facesculpt::Vec3(0, 0, 5);
  facesculpt::ops::Drag drag;
  drag.point.vertex = v;
  drag.to = target;
  auto r = editor.apply(drag);
  if (!r) return std::fprintf(stderr, "consumer: %s\n", r.error().c_str()), 1;
  const double miss = (editor.face()[v] - target).norm();
  std::printf("consumer: nose tip %.2f mm from its target after %d Gauss-Newton iterations\n", miss, r->gn_iterations);
  return miss < 1.0 ? 0 : 1;
}
