#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "args.h"
#include "commands.h"
#include "model/model_io.h"
#if FACESCULPT_HAVE_CERES
#include "solver/ceres/ceres_solver.h"
#endif
#include "bench/gesture.h"
#include "bench/scenarios.h"
#include "solver/alm_problem.h"
#include "solver/gauss_newton.h"
#if FACESCULPT_HAVE_VULKAN
#include "vulkan_solver.h"
#endif

namespace facesculpt::cli {
namespace {

const Command kBench = {
    "bench",
    "Times the ALM solve on the benchmark edits (each from the mean face, with the paper's weights\n"
    "for its mode): direct (nose tip 10 mm forward), semantic (age +20 years), anatomical (jaw 5 mm\n"
    "forward), and on request bones (chin 6 mm forward, the bones' coefficients as unknowns). The\n"
    "median and minimum over --runs timed solves after one warm-up. The vulkan backend keeps the\n"
    "parameters on the device (each run starts from the rest parameters by a device copy) and also\n"
    "reports the bytes it moved, its dispatches and per-kernel times.\n"
    "The gesture scenario runs the studio's path instead, through the editor: a nose-tip drag of\n"
    "10 mm and an age slider from 0 to 20, each over --frames frames (warm-started, the studio's\n"
    "per-frame iterations) and then released; per frame its time and the bytes moved. Every\n"
    "backend's result is also evaluated in double by the CPU reference (dE/E cpu: its energy\n"
    "against the cpu backend's), so that no backend wins by stopping early. See docs/performance.md.",
    "--model MODEL[,MODEL...] [--backend cpu,vulkan,ceres] [--scenario direct,semantic,anatomical,bones,gesture] "
    "[--runs N] [--frames N] [--threads N] [--overlap moments|per-vertex] [--scaling] [--json]",
    {{"model", "MODEL", "model file, or several comma-separated", ""},
     {"backend", "LIST",
      "comma-separated backends: cpu (the reference), vulkan, ceres (sparse normal Cholesky), ceres-cgnr, "
      "ceres-dense",
#if FACESCULPT_HAVE_CERES
      "cpu,ceres"},
#else
      "cpu"},
#endif
     {"device", "NAME", "vulkan device: index or part of its name (default: the best; $FACESCULPT_DEVICE)", ""},
     {"validation", "", "vulkan: enable the Khronos validation layer (slower; fails on any message)", ""},
     {"scenario", "LIST",
      "comma-separated scenarios: direct, semantic, anatomical, bones (a chin drag with the bones as unknowns: "
      "backends that keep them fixed are left out), gesture",
      "direct,semantic,anatomical"},
     {"frames", "N", "gesture: frames before the release", "60"},
     {"runs", "N", "timed runs per backend and scenario", "5"},
     {"energy-tolerance", "T",
      "fail (exit 1) when a backend's converged energy differs from the cpu reference's by more than T, relatively "
      "(the cpu backend in --backend)",
      "1e-5"},
     {"max-iterations", "N", "Gauss-Newton iteration cap", "30"},
     {"threads", "N", "CPU threads of the cpu and ceres backends (0: the machine's cores)", "0"},
     {"overlap", "HOW",
      "how the cpu backend sums the overlap's blocks of H: moments (as the Vulkan kernels do) or per-vertex (for "
      "validation)",
      "moments"},
     {"scaling", "",
      "with several --model files (e.g. built with --subdivide 0, 1, 2 from one corpus): time per vertex, largest over "
      "smallest",
      ""},
     {"json", "", "one JSON object per line per backend and scenario", ""}}};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string x; std::getline(ss, x, ',');)
    if (!x.empty()) out.push_back(x);
  return out;
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[std::min(v.size() - 1, size_t(p * double(v.size() - 1) + 0.5))];
}

// One gesture's figures: the moves (every frame after the begin) by their median, 95th
// percentile and worst; the begin and the release apart (they bring and solve a whole region).
void print_gesture(const GestureRun& run, const std::string& backend, const std::string& device, const Model& model,
                   bool json) {
  std::vector<double> ms, solve_ms, h2d, d2h, pcg;
  for (size_t i = 1; i < run.frames.size(); ++i) {
    ms.push_back(run.frames[i].ms);
    solve_ms.push_back(run.frames[i].solve_ms);
    pcg.push_back(run.frames[i].pcg_iterations);
    h2d.push_back(double(run.frames[i].h2d_bytes));
    d2h.push_back(double(run.frames[i].d2h_bytes));
  }
  const GestureFrame& begin = run.frames.front();
  if (json) {
    nlohmann::ordered_json j = {{"backend", backend},
                                {"scenario", "gesture-" + run.name},
                                {"vertices", model.mean_face.size()},
                                {"patches", model.patches.size()},
                                {"frames", run.frames.size()},
                                {"frame_ms_median", percentile(ms, 0.5)},
                                {"frame_ms_p95", percentile(ms, 0.95)},
                                {"frame_ms_max", percentile(ms, 1)},
                                {"solve_ms_per_frame_median", percentile(solve_ms, 0.5)},
                                {"h2d_bytes_per_frame_median", percentile(h2d, 0.5)},
                                {"h2d_bytes_per_frame_max", percentile(h2d, 1)},
                                {"d2h_bytes_per_frame_median", percentile(d2h, 0.5)},
                                {"d2h_bytes_per_frame_max", percentile(d2h, 1)},
                                {"pcg_iterations_per_frame_median", percentile(pcg, 0.5)},
                                {"release_gn_iterations", run.end.gn_iterations},
                                {"release_pcg_iterations", run.end.pcg_iterations},
                                {"frame_lag_rms_mm", run.frame_lag_rms_mm},
                                {"frame_lag_max_mm", run.frame_lag_max_mm},
                                {"begin_ms", begin.ms},
                                {"begin_h2d_bytes", begin.h2d_bytes},
                                {"begin_d2h_bytes", begin.d2h_bytes},
                                {"release_ms", run.end.ms},
                                {"release_h2d_bytes", run.end.h2d_bytes},
                                {"release_d2h_bytes", run.end.d2h_bytes},
                                {"device", device}};
    if (run.name == "drag") j["miss_mm"] = run.miss_mm, j["frame_miss_mm"] = run.frame_miss_mm;
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf(
        "%-8s gesture-%-5s %4zu frames: ms median %.1f (solve %.1f) p95 %.1f max %.1f; bytes/frame h2d %.0f (max %.0f) "
        "d2h %.0f (max %.0f); pcg/frame %.0f; last frame from released: rms %.3f max %.3f mm; release %.1f ms%s\n",
        backend.c_str(), run.name.c_str(), run.frames.size(), percentile(ms, 0.5), percentile(solve_ms, 0.5),
        percentile(ms, 0.95), percentile(ms, 1), percentile(h2d, 0.5), percentile(h2d, 1), percentile(d2h, 0.5),
        percentile(d2h, 1), percentile(pcg, 0.5), run.frame_lag_rms_mm, run.frame_lag_max_mm, run.end.ms,
        run.name == "drag" ? (", miss " + std::to_string(run.frame_miss_mm) + " mm at the last frame, " +
                              std::to_string(run.miss_mm) + " after the release")
                                 .c_str()
                           : "");
  }
  std::fflush(stdout);
}

// One backend and scenario on one model, for --scaling.
struct ScalingPoint {
  std::string backend, scenario;
  size_t vertices;
  double ms_per_kvertex, ms_per_gn_iteration;
};

// Per backend and scenario across the models: the time per vertex at the largest model over
// that at the smallest (1: linear scaling).
void print_scaling(const std::vector<ScalingPoint>& points, bool json) {
  std::map<std::pair<std::string, std::string>, std::vector<ScalingPoint>> groups;
  for (const ScalingPoint& p : points) groups[{p.backend, p.scenario}].push_back(p);
  if (!json) std::printf("\nscaling (time per vertex, largest model / smallest):\n");
  for (auto& [key, list] : groups) {
    std::stable_sort(list.begin(), list.end(), [](const auto& a, const auto& b) { return a.vertices < b.vertices; });
    const double ratio = list.back().ms_per_kvertex / list.front().ms_per_kvertex;
    if (json) {
      nlohmann::ordered_json j = {{"scaling", key.second},
                                  {"backend", key.first},
                                  {"vertices_smallest", list.front().vertices},
                                  {"vertices_largest", list.back().vertices},
                                  {"per_vertex_ratio", ratio}};
      std::printf("%s\n", j.dump().c_str());
    } else {
      std::printf("%-8s %-11s %zu -> %zu vertices: %.2f ms/kvert -> %.2f ms/kvert, ratio %.2f\n", key.first.c_str(),
                  key.second.c_str(), list.front().vertices, list.back().vertices, list.front().ms_per_kvertex,
                  list.back().ms_per_kvertex, ratio);
    }
  }
}

}  // namespace

int run_bench(int argc, char** argv) {
  auto args = Args::parse(kBench, argc, argv, 2);
  if (!args) return std::fprintf(stderr, "%s\n", args.error().c_str()), 2;
  if (args->help()) return std::printf("%s", help_text(kBench).c_str()), 0;
  if (!args->has("model")) return std::fprintf(stderr, "facesculpt bench: --model MODEL is required\n"), 2;
  auto runs = args->get_int("runs", 1, 1000);
  if (!runs) return std::fprintf(stderr, "%s\n", runs.error().c_str()), 2;
  auto iters = args->get_int("max-iterations", 1, 1000);
  if (!iters) return std::fprintf(stderr, "%s\n", iters.error().c_str()), 2;
  auto threads = args->get_int("threads", 0, 256);
  if (!threads) return std::fprintf(stderr, "%s\n", threads.error().c_str()), 2;
  auto frames = args->get_int("frames", 1, 100000);
  if (!frames) return std::fprintf(stderr, "%s\n", frames.error().c_str()), 2;
  auto tolerance = args->get_double("energy-tolerance", 0, 1);
  if (!tolerance) return std::fprintf(stderr, "%s\n", tolerance.error().c_str()), 2;
  const std::vector<std::string> paths = split(args->get("model"));
  const bool scaling = args->flag("scaling");
  if (scaling && paths.size() < 2)
    return std::fprintf(stderr, "facesculpt bench: --scaling needs two or more models (--model A.fsm,B.fsm,...)\n"), 2;
  std::vector<std::string> scenario_names;
  bool gestures = false;
  for (const auto& name : split(args->get("scenario"))) {
    if (name == "gesture") gestures = true;
    else scenario_names.push_back(name);
  }
  auto known = [](const std::string& b) {
    return b == "cpu" || b == "vulkan" || b == "ceres" || b == "ceres-cgnr" || b == "ceres-dense";
  };
  for (const auto& backend : split(args->get("backend")))
    if (!known(backend))
      return std::fprintf(stderr,
                          "facesculpt bench: unknown backend '%s' (cpu, vulkan, ceres, ceres-cgnr, ceres-dense)\n",
                          backend.c_str()),
             2;
  // Known but not in this build: a clear error rather than a silent substitute, since a
  // benchmark's numbers are only worth anything for the backend they name.
  for (const auto& backend : split(args->get("backend"))) {
    const bool ceres = backend.rfind("ceres", 0) == 0;
    if ((ceres && !FACESCULPT_HAVE_CERES) || (backend == "vulkan" && !FACESCULPT_HAVE_VULKAN))
      return std::fprintf(stderr, "facesculpt bench: backend '%s' is not in this build (built without %s)\n",
                          backend.c_str(), ceres ? "Ceres" : "Vulkan"),
             2;
  }
  // The cpu reference solves first whatever the order given, so that every other backend's
  // energy_vs_cpu is measured against it.
  std::vector<std::string> backends = split(args->get("backend"));
  std::stable_partition(backends.begin(), backends.end(), [](const std::string& b) { return b == "cpu"; });
  std::string energy_failure;  // the first backend and scenario past --energy-tolerance
  SolveOptions base;
  base.max_iterations = static_cast<int>(*iters);
  base.threads = static_cast<int>(*threads);
  const int cpu_threads = solve_threads(base);
  const std::string cpu_device = "CPU (" + std::to_string(cpu_threads) + (cpu_threads == 1 ? " thread)" : " threads)");
#if FACESCULPT_HAVE_VULKAN
  // The Vulkan context is made once (it loads the device); a solver per model.
  std::unique_ptr<VulkanContext> context;
  if (std::find(backends.begin(), backends.end(), "vulkan") != backends.end()) {
    ContextOptions co;
    co.validation = args->flag("validation");
    co.device = args->get("device");
    auto ctx = VulkanContext::create(co);
    if (!ctx) return std::fprintf(stderr, "facesculpt bench: %s\n", ctx.error().c_str()), 1;
    context = std::move(*ctx);
  }
#endif
  const std::string overlap = args->get("overlap");
  if (overlap != "moments" && overlap != "per-vertex")
    return std::fprintf(stderr, "facesculpt bench: --overlap must be moments or per-vertex (got '%s')\n",
                        overlap.c_str()),
           2;
  const OverlapAssembly cpu_overlap = overlap == "moments" ? OverlapAssembly::kMoments : OverlapAssembly::kPerVertex;
  auto make_solver = [cpu_overlap](const std::string& b) -> std::unique_ptr<Solver> {
    if (b == "cpu") return std::make_unique<GaussNewtonSolver>(cpu_overlap);
#if FACESCULPT_HAVE_CERES
    if (b == "ceres") return std::make_unique<CeresAlmSolver>("sparse_normal_cholesky");
    if (b == "ceres-cgnr") return std::make_unique<CeresAlmSolver>("cgnr");
    if (b == "ceres-dense") return std::make_unique<CeresAlmSolver>("dense_normal_cholesky");
#endif
    return nullptr;
  };
  const bool json = args->flag("json");
  if (!json && !scenario_names.empty())
    std::printf("%-8s %-11s %8s %8s %6s %9s %4s %5s %12s %12s %10s %10s %8s %8s %7s %9s %9s %9s\n", "backend",
                "scenario", "vertices", "unknowns", "resid", "patches", "gn", "pcg", "E initial", "E final",
                "ms median", "ms min", "h2d B", "d2h B", "threads", "dE/E cpu", "ms/kvert", "ms/GN it");
  std::vector<ScalingPoint> points;
  for (const std::string& path : paths) {
    auto model = load_model(path);
    if (!model) return std::fprintf(stderr, "facesculpt bench: %s\n", model.error().c_str()), 1;
    std::vector<Scenario> scenarios;
    for (const auto& name : scenario_names) {
      auto s = make_scenario(*model, name);
      if (!s) return std::fprintf(stderr, "facesculpt bench: %s\n", s.error().c_str()), 2;
      scenarios.push_back(std::move(*s));
    }
#if FACESCULPT_HAVE_VULKAN
    std::unique_ptr<VulkanSolver> vulkan;  // creating it compiles the kernels for this model
    if (context && !scenarios.empty()) {
      VulkanSolverOptions vo;
      vo.profile = true;
      auto vs = VulkanSolver::create(context.get(), *model, vo);
      if (!vs) return std::fprintf(stderr, "facesculpt bench: %s\n", vs.error().c_str()), 1;
      vulkan = std::move(*vs);
    }
#endif
    // Every backend's result in the CPU's double-precision energy, against the CPU reference's.
    std::map<std::string, double> cpu_energy;
    for (const auto& backend : backends) {
      for (const Scenario& sc : scenarios) {
        auto solver = backend == "vulkan" ? nullptr : make_solver(backend);
        if (sc.constraints.bones.count() > 0 && solver && !solver->solves_bones()) continue;  // ceres
        const SolveOptions opt = base;
        std::vector<double> ms;
        SolveReport rep;
        std::vector<PatchParams> result;
        uint64_t first_h2d = 0;             // the warm-up's upload: the whole constraint set, new to the device
        for (int r = 0; r <= *runs; ++r) {  // run 0 is the warm-up
          auto params = rest_params(*model);
#if FACESCULPT_HAVE_VULKAN
          if (!solver)
            if (auto st = vulkan->reset_to_rest(); !st)
              return std::fprintf(stderr, "facesculpt bench: %s\n", st.error().c_str()), 1;
#endif
          const auto t0 = std::chrono::steady_clock::now();
#if FACESCULPT_HAVE_VULKAN
          auto out = solver ? solver->solve(*model, sc.bones, sc.constraints, &params, opt)
                            : vulkan->solve_resident(sc.bones, sc.constraints, opt);
#else
          auto out = solver->solve(*model, sc.bones, sc.constraints, &params, opt);
#endif
          const double t = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
          if (!out) return std::fprintf(stderr, "facesculpt bench: %s: %s\n", sc.name.c_str(), out.error().c_str()), 1;
          rep = *out;
          result = std::move(params);
          if (r == 0) first_h2d = rep.h2d_bytes;
          if (r > 0) ms.push_back(t);
        }
#if FACESCULPT_HAVE_VULKAN
        if (!solver) {
          auto p = vulkan->read_params();
          if (!p) return std::fprintf(stderr, "facesculpt bench: %s\n", p.error().c_str()), 1;
          result = std::move(*p);
        }
#endif
        AlmProblem problem(*model, sc.bones, sc.constraints);
        if (sc.constraints.bones.count() > 0) problem.set_bone_coefficients(rep.bone_coefficients);
        const double e_double = problem.energy(result);
        if (backend == "cpu") cpu_energy[sc.name] = e_double;
        const auto cpu = cpu_energy.find(sc.name);
        const double de = cpu == cpu_energy.end() ? NAN : (e_double - cpu->second) / cpu->second;
        if (std::isfinite(de) && std::abs(de) > *tolerance && energy_failure.empty()) {
          char why[160];
          std::snprintf(why, sizeof why, "%s, %s: energy %+.2e from the cpu reference's (--energy-tolerance %.1e)",
                        backend.c_str(), sc.name.c_str(), de, *tolerance);
          energy_failure = why;
        }
        std::sort(ms.begin(), ms.end());
        const double median = ms.size() % 2 ? ms[ms.size() / 2] : 0.5 * (ms[ms.size() / 2 - 1] + ms[ms.size() / 2]);
        const double per_kvert = median / (model->mean_face.size() / 1000.0);
        const double per_gn = median / std::max(1, rep.gn_iterations);
        const int used_threads =
            solver ? cpu_threads : 1;  // the Vulkan backend: the host thread that records and waits
        points.push_back({backend, sc.name, model->mean_face.size(), per_kvert, per_gn});
        if (json) {
          nlohmann::ordered_json j = {{"backend", backend},
                                      {"scenario", sc.name},
                                      {"model", path},
                                      {"vertices", model->mean_face.size()},
                                      {"patches", model->patches.size()},
                                      {"modes", model->modes},
                                      {"unknowns", rep.unknowns},
                                      {"residuals", rep.residuals},
                                      {"gn_iterations", rep.gn_iterations},
                                      {"pcg_iterations", rep.pcg_iterations},
                                      {"pcg_residual", rep.pcg_residual},
                                      {"initial_energy", rep.initial_energy},
                                      {"final_energy", rep.final_energy},
                                      {"final_energy_double", e_double},
                                      {"ms_median", median},
                                      {"ms_min", ms.front()},
                                      {"ms_per_kvertex", per_kvert},
                                      {"ms_per_gn_iteration", per_gn},
                                      {"runs", ms.size()},
                                      {"threads", used_threads},
                                      {"h2d_bytes", rep.h2d_bytes},
                                      {"d2h_bytes", rep.d2h_bytes},
                                      {"dispatches", rep.dispatches}};
          if (std::isfinite(de)) j["energy_vs_cpu"] = de;
          if (solver) {
            j["device"] = cpu_device;
          } else {
#if FACESCULPT_HAVE_VULKAN
            j["device"] = vulkan->device_name();
            j["h2d_bytes_first"] = first_h2d;
            j["dispatches_recorded"] = vulkan->last_traffic().dispatches_recorded;
            nlohmann::ordered_json kernels;
            for (const KernelTime& k : vulkan->last_kernel_times())
              kernels[k.kernel] = {{"dispatches", k.dispatches}, {"ms", k.ms}};
            j["kernels"] = kernels;
#else
            (void)first_h2d;  // only the Vulkan backend reports it
#endif
          }
          std::printf("%s\n", j.dump().c_str());
        } else {
          char dE[32] = "-";
          if (std::isfinite(de)) std::snprintf(dE, sizeof dE, "%+.1e", de);
          std::printf(
              "%-8s %-11s %8zu %8d %6d %9zu %4d %5d %12.5g %12.5g %10.1f %10.1f %8llu %8llu %7d %9s %9.2f %9.1f\n",
              backend.c_str(), sc.name.c_str(), model->mean_face.size(), rep.unknowns, rep.residuals,
              model->patches.size(), rep.gn_iterations, rep.pcg_iterations, rep.initial_energy, rep.final_energy,
              median, ms.front(), (unsigned long long)rep.h2d_bytes, (unsigned long long)rep.d2h_bytes, used_threads,
              dE, per_kvert, per_gn);
        }
        std::fflush(stdout);
      }
    }
    if (!gestures) continue;
    for (const auto& backend : backends) {
      Editor editor(*model);
      std::unique_ptr<Solver> solver = backend == "vulkan" ? nullptr : make_solver(backend);
      ByteCounter bytes = [] { return std::pair<uint64_t, uint64_t>(0, 0); };
      LiveFace live = [&editor]() -> Result<std::vector<Vec3>> { return editor.face(); };
      std::string device = cpu_device;
#if FACESCULPT_HAVE_VULKAN
      if (backend == "vulkan") {  // a solver for the editor's own copy of the model
        VulkanContext* ctx = context.get();
        auto vs = VulkanSolver::create(ctx, editor.model());
        if (!vs) return std::fprintf(stderr, "facesculpt bench: %s\n", vs.error().c_str()), 1;
        solver = std::move(*vs);
        bytes = [ctx] {
          const HostTraffic t = ctx->host_traffic();
          return std::pair<uint64_t, uint64_t>(t.h2d_bytes, t.d2h_bytes);
        };
        device = ctx->device_name();
        VulkanSolver* gpu = static_cast<VulkanSolver*>(solver.get());
        live = [gpu] { return gpu->read_face(); };
      }
#endif
      editor.set_solver(solver.get());
      for (const char* name : {"drag", "age"}) {
        if (auto st = editor.reset(1); !st)
          return std::fprintf(stderr, "facesculpt bench: %s\n", st.error().c_str()), 1;
        auto run = run_gesture(&editor, name, int(*frames), bytes, live);
        if (!run) return std::fprintf(stderr, "facesculpt bench: %s\n", run.error().c_str()), 1;
        print_gesture(*run, backend, device, *model, json);
      }
    }
  }
  if (scaling) print_scaling(points, json);
  if (!energy_failure.empty()) return std::fprintf(stderr, "facesculpt bench: %s\n", energy_failure.c_str()), 1;
  return 0;
}

}  // namespace facesculpt::cli
