#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "args.h"
#include "atomic_output.h"
#include "commands.h"
#include "editor/editor.h"
#include "editor/face_export.h"
#include "editor/session.h"
#include "model/model_io.h"
#include "solver_backend.h"

namespace facesculpt::cli {
namespace {

using json = nlohmann::json;

const Command kSculpt = {
    "sculpt",
    "Applies a sculpt script (docs/script.md) to a model's mean face, or to a saved session, and\n"
    "writes the face and bones (.gltf/.glb/.obj), the session and a per-op report. Every op is\n"
    "checked before the first one runs; on any error nothing is written.",
    "--model MODEL [--script EDITS.json] [--open SESSION] [--save SESSION] [--out FILE] [--backend B] "
    "[--report REPORT.json] [--lods N] [--head-only] [--with-bones]",
    {{"model", "MODEL", "model file", ""},
     {"script", "EDITS.json", "the ops to apply: {\"version\": 1, \"ops\": [...]}", ""},
     {"open", "SESSION",
      "continue from a session saved with --save, or from a .gltf/.glb that sculpt wrote (same model)", ""},
     {"save", "SESSION", "write the session: the model's identity and every op so far, undo history included", ""},
     {"out", "FILE",
      "write the sculpt: .gltf/.glb the whole character (body, skeleton, eyes), .obj the face, skull and jaw", ""},
     {"head-only", "",
      "a .gltf/.glb of the head alone (face, skull, jaw, eyes, teeth, tongue), as a model without a character writes",
      ""},
     {"with-bones", "", "the character's skull and jaw as meshes too (hidden by default in engines: leave them out)",
      ""},
     {"lods", "N", "levels of detail of the face in a .gltf/.glb: 1 + up to the model's subdivisions coarser ones",
      "1"},
     {"backend", "B", "vulkan (falls back to cpu, and says so) or cpu", "vulkan"},
     {"device", "NAME", "vulkan device: index or part of its name", ""},
     {"report", "REPORT.json", "per op: index, kind, backend, solve time, iterations, energies", ""},
     {"seed", "S", "seed of the random holds", "1"},
     {"quiet", "", "no progress on stderr", ""}}};

// Before anything runs: each output's directory exists, --out names a known format, and `lods`
// levels of detail go to a glTF. Returns 0, or the exit code after printing why.
int check_outputs(const Args& args, int lods) {
  for (const char* out : {"out", "save", "report"})
    if (args.has(out)) {
      const std::filesystem::path p = args.get(out);
      if (p.has_parent_path() && !std::filesystem::is_directory(p.parent_path()))
        return std::fprintf(stderr, "facesculpt sculpt: --%s %s: no such directory\n", out, p.string().c_str()), 1;
    }
  if (args.has("out")) {
    const std::string ext = std::filesystem::path(args.get("out")).extension().string();
    if (ext != ".gltf" && ext != ".glb" && ext != ".obj")
      return std::fprintf(stderr, "facesculpt sculpt: --out %s: use .gltf, .glb or .obj\n", args.get("out").c_str()), 2;
  }
  if (lods > 1 && std::filesystem::path(args.get("out")).extension() == ".obj")
    return std::fprintf(stderr, "facesculpt sculpt: --lods needs --out FILE.gltf or .glb\n"), 2;
  return 0;
}

// The outputs asked for, each written whole or not at all. A glTF is a game asset: the sliders'
// morph targets and the character code that --open reads back.
Status write_outputs(const Args& args, int lods, const Editor& editor, const std::string& model_id,
                     const SolverBackend& solver, const json& report, double seconds) {
  const Session session = session_of(editor, model_id, solver.name);
  if (args.has("out"))
    if (auto st =
            export_editor(args.get("out"), editor, session,
                          {.lods = lods, .head_only = args.flag("head-only"), .with_bones = args.flag("with-bones")});
        !st)
      return st;
  if (args.has("save"))
    if (auto st = write_session(args.get("save"), session); !st) return st;
  if (args.has("report")) {
    const json j = {{"backend", solver.description}, {"seconds", seconds}, {"ops", report}};
    if (auto st = write_file_atomic(args.get("report"), j.dump(1) + "\n"); !st) return st;
  }
  return Ok{};
}

}  // namespace

int run_sculpt(int argc, char** argv) {
  auto args = Args::parse(kSculpt, argc, argv, 2);
  if (!args) return std::fprintf(stderr, "%s\n", args.error().c_str()), 2;
  if (args->help()) return std::printf("%s", help_text(kSculpt).c_str()), 0;
  if (!args->has("model")) return std::fprintf(stderr, "facesculpt sculpt: --model MODEL is required\n"), 2;
  const std::string backend = args->get("backend");
  if (backend != "vulkan" && backend != "cpu")
    return std::fprintf(stderr, "facesculpt sculpt: --backend must be vulkan or cpu\n"), 2;
  auto seed = args->get_int("seed", 0, 1L << 40);
  if (!seed) return std::fprintf(stderr, "%s\n", seed.error().c_str()), 2;
  const bool quiet = args->flag("quiet");
  auto model = load_model(args->get("model"));
  if (!model) return std::fprintf(stderr, "facesculpt sculpt: %s\n", model.error().c_str()), 1;
  const std::string model_id = model_identity(args->get("model"));

  // Everything to run: the session's ops, then the script's; all checked before any runs.
  Session prior;
  prior.seed = uint64_t(*seed);
  if (args->has("open")) {
    auto s = read_session(args->get("open"), *model, model_id);
    if (!s) return std::fprintf(stderr, "facesculpt sculpt: %s\n", s.error().c_str()), 1;
    prior = std::move(*s);
  }
  std::vector<EditOp> script;
  if (args->has("script")) {
    auto ops = read_script(args->get("script"), *model);
    if (!ops) return std::fprintf(stderr, "facesculpt sculpt: %s\n", ops.error().c_str()), 1;
    script = std::move(*ops);
  }
  auto lods = args->get_int("lods", 1, model->subdivisions + 1);
  if (!lods)
    return std::fprintf(stderr, "%s (1 + the model's subdivisions, %d)\n", lods.error().c_str(), model->subdivisions),
           2;
  if (int code = check_outputs(*args, int(*lods)); code) return code;

  Editor editor(std::move(*model), prior.seed);
  auto solver = make_solver_backend(editor.model(), backend, args->get("device"));
  if (!solver) return std::fprintf(stderr, "facesculpt sculpt: %s\n", solver.error().c_str()), 2;
  if (!solver->fallback_note.empty() && !quiet)
    std::fprintf(stderr, "facesculpt sculpt: %s\n", solver->fallback_note.c_str());
  editor.set_solver(solver->solver.get());
  if (!quiet) std::fprintf(stderr, "sculpt: backend %s\n", solver->description.c_str());

  const auto t0 = std::chrono::steady_clock::now();
  if (auto st = replay(&editor, prior.ops); !st)
    return std::fprintf(stderr, "facesculpt sculpt: session %s: %s\n", args->get("open").c_str(), st.error().c_str()),
           1;
  if (!prior.face.empty() && face_hash(editor.face()) != prior.face && !quiet)
    std::fprintf(stderr,
                 "facesculpt sculpt: note: the session was saved with another backend or build; its face is "
                 "reproduced by re-solving, not bit for bit\n");
  json report = json::array();
  for (size_t i = 0; i < script.size(); ++i) {
    auto rep = apply_numbered(&editor, script[i], i);
    if (!rep)
      return std::fprintf(stderr, "facesculpt sculpt: script %s: %s\n", args->get("script").c_str(),
                          rep.error().c_str()),
             1;
    const OpReport& r = *rep;
    const std::string name = edit_op_name(script[i]);
    report.push_back({{"index", i},
                      {"op", name},
                      {"backend", solver->name},
                      {"solved", r.solved},
                      {"solve_ms", r.solve_ms},
                      {"gn_iterations", r.gn_iterations},
                      {"pcg_iterations", r.pcg_iterations},
                      {"energy_before", r.energy_before},
                      {"energy_after", r.energy_after}});
    if (!quiet)
      std::fprintf(stderr, "sculpt: op %zu %s%s\n", i, name.c_str(),
                   r.solved ? (" (" + std::to_string(r.gn_iterations) + " GN its, " +
                               std::to_string(int(std::lround(r.solve_ms))) + " ms)")
                                  .c_str()
                            : "");
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  if (auto st = write_outputs(*args, int(*lods), editor, model_id, *solver, report, seconds); !st)
    return std::fprintf(stderr, "facesculpt sculpt: %s\n", st.error().c_str()), 1;
  if (!quiet) std::fprintf(stderr, "sculpt: %zu ops in %.2f s\n", editor.log().size(), seconds);
  return 0;
}

}  // namespace facesculpt::cli
