#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>

#include "args.h"
#include "atomic_output.h"
#include "commands.h"
#include "corpus/corpus_builder.h"
#include "corpus/corpus_report.h"

namespace facesculpt::cli {
namespace {

std::string default_data_dir() {
  if (const char* env = std::getenv("FACESCULPT_DATA"); env && *env) return env;
  return (std::filesystem::path(FACESCULPT_SOURCE_DIR) / ".." / "shared" / "data").lexically_normal().string();
}

const Command kCorpus = {
    "corpus",
    "Synthesizes the open stand-in corpus: per subject a skin (MakeHuman hm08 head), a skull and a\n"
    "jaw (ArtiSynth, registered and warped), in shared topologies, with labels and an anatomical\n"
    "sanity report. Deterministic for a given seed. See docs/corpus.md.",
    "--out OUT [--data DIR] [--subjects N] [--seed S] [--ict-identity S] [--quiet] [--force]",
    {{"out", "OUT", "output directory (must not exist or be empty, unless --force)", ""},
     {"data", "DIR", "the open data (MakeHuman + ArtiSynth); $FACESCULPT_DATA overrides the default",
      default_data_dir()},
     {"subjects", "N", "number of subjects, balanced across gender and ethnicity", "240"},
     {"seed", "S", "random seed (non-negative integer)", "1"},
     {"ict-identity", "S",
      "per subject, ICT identity modes with weights N(0, S^2) on top of the MakeHuman targets (0: none; 1: the ICT "
      "model's own spread; at most 3)",
      "0"},
     {"config", "FILE", "generator settings", std::string(FACESCULPT_ASSETS_DIR) + "/stand_in_corpus.json"},
     {"threads", "N", "worker threads", "2"},
     {"force", "", "replace OUT if it exists (only once the new corpus is complete)", ""},
     {"quiet", "", "no progress on stderr", ""}}};

// A counter per stage on stderr: rewritten in place on a terminal, one line per stage otherwise.
Progress stderr_progress(bool quiet) {
  if (quiet) return {};
  bool tty = ::isatty(2);
  return [tty, last = std::string(), last_pct = -1](const std::string& stage, int done, int total) mutable {
    int pct = total ? 100 * done / total : 100;
    if (stage == last && pct == last_pct) return;
    if (stage != last) last_pct = -1;
    last = stage;
    if (tty) {
      std::fprintf(stderr, "\rcorpus: %-40s %3d%% (%d/%d)", stage.c_str(), pct, done, total);
      if (done == total) std::fprintf(stderr, "\n");
    } else if (done == total || (pct / 25 != last_pct / 25 && done > 0)) {
      std::fprintf(stderr, "corpus: %s %d/%d\n", stage.c_str(), done, total);
    }
    last_pct = pct;
  };
}

}  // namespace

int run_corpus(int argc, char** argv) {
  auto args = Args::parse(kCorpus, argc, argv, 2);
  if (!args) return std::fprintf(stderr, "%s\n", args.error().c_str()), 2;
  if (args->help()) return std::printf("%s", help_text(kCorpus).c_str()), 0;
  if (!args->has("out")) return std::fprintf(stderr, "facesculpt corpus: --out OUT is required\n"), 2;
  auto subjects = args->get_int("subjects", 1, 100000);
  if (!subjects) return std::fprintf(stderr, "%s\n", subjects.error().c_str()), 2;
  auto seed = args->get_int("seed", 0, std::numeric_limits<long>::max());
  if (!seed) return std::fprintf(stderr, "%s\n", seed.error().c_str()), 2;
  auto threads = args->get_int("threads", 1, 64);
  if (!threads) return std::fprintf(stderr, "%s\n", threads.error().c_str()), 2;
  auto ict_sd = args->get_double("ict-identity", 0, 3);
  if (!ict_sd) return std::fprintf(stderr, "%s\n", ict_sd.error().c_str()), 2;
  auto config = load_corpus_config(args->get("config"));
  if (!config) return std::fprintf(stderr, "facesculpt corpus: %s\n", config.error().c_str()), 1;

  CorpusOptions opt;
  opt.data_dir = args->get("data");
  opt.subjects = static_cast<int>(*subjects);
  opt.seed = static_cast<uint64_t>(*seed);
  opt.config = *config;
  opt.threads = static_cast<int>(*threads);
  opt.ict_identity_sd = *ict_sd;
  opt.progress = stderr_progress(args->flag("quiet"));
  const std::filesystem::path out = args->get("out");
  // Fail on an unusable output before the long work, not after.
  if (auto st = check_output_directory(out, args->flag("force")); !st)
    return std::fprintf(stderr, "facesculpt corpus: %s\n", st.error().c_str()), 1;
  auto corpus = build_corpus(opt);
  if (!corpus) return std::fprintf(stderr, "facesculpt corpus: %s\n", corpus.error().c_str()), 1;
  std::map<std::string, double> published;
  for (const auto& [k, v] : opt.config.at("published_thickness_mm").items())
    if (v.is_number()) published[k] = v.get<double>();
  CorpusSanity sanity = measure_corpus(*corpus, published, opt.threads, opt.progress);
  auto st = write_corpus(*corpus, sanity_json(sanity), out, args->flag("force"), opt.progress);
  if (!st) return std::fprintf(stderr, "facesculpt corpus: %s\n", st.error().c_str()), 1;

  const auto& c = *corpus;
  std::printf("corpus: %d subjects in %s\n", opt.subjects, out.string().c_str());
  std::printf("  face %zu vertices / %zu faces, skull %zu / %zu, jaw %zu / %zu (mm, +Y up, +Z forward)\n",
              c.face[0].size(), c.face_F.size(), c.skull[0].size(), c.skull_F.size(), c.jaw[0].size(), c.jaw_F.size());
  std::printf("  bones inside the skin: %d of %d subjects entirely; lowest fraction %.5f\n", sanity.subjects_all_inside,
              opt.subjects, sanity.min_inside_fraction);
  std::printf("  soft-tissue thickness (mm)   published   mean    min    max\n");
  auto summary = sanity_json(sanity)["summary"]["landmark_thickness"];
  for (const auto& [name, t] : summary.items())
    std::printf("    %-24s %8.1f %8.1f %6.1f %6.1f\n", name.c_str(), t["published_mm"].get<double>(),
                t["mean_mm"].get<double>(), t["min_mm"].get<double>(), t["max_mm"].get<double>());
  std::printf("  correlation of thickness with BMI: %.3f\n", sanity.thickness_bmi_correlation);
  std::printf(
      "  folds relaxed out of %d of %d subjects (largest move median %.2f mm, max %.2f); left: "
      "%d subjects with triangles turned against the mean (at most %d), %d folded back (at most %d)\n",
      sanity.subjects_relaxed, opt.subjects, sanity.median_relaxation_mm, sanity.largest_relaxation_mm,
      sanity.subjects_turned, sanity.most_turned, sanity.subjects_folded, sanity.most_folded);
  if (c.has_ict)
    std::printf("  ICT face: fit %.2f mm RMS, %.2f mm max over %d face vertices; %zu expressions; identity spread %g\n",
                c.ict.fit_rms_mm, c.ict.fit_max_mm, c.ict.fit_vertices, c.expressions.size(), c.ict_identity_sd);
  return 0;
}

}  // namespace facesculpt::cli
