#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "args.h"
#include "commands.h"
#include "model/corpus_reader.h"
#include "model/model_builder.h"
#include "model/model_io.h"

namespace facesculpt::cli {
namespace {

const Command kBuild = {
    "build",
    "Builds the anatomical local model from a corpus directory (the stand-in from\n"
    "`facesculpt corpus`, or scans in the same format): patches, per-patch PCA, anatomical\n"
    "samples and their sparse subspace, bone PCA, semantic directions. See docs/model.md.",
    "--corpus DIR --out MODEL [--patches K] [--modes M] [--subdivide L] [--sample-stride N] [--holdout H] [--seed S] "
    "[--band B] [--mouth-corner-band B] [--mouth-corner-radius R] [--bone-point-subspace] [--asymmetric]",
    {{"corpus", "DIR", "corpus directory", ""},
     {"out", "MODEL", "model file to write (refused if it exists, unless --force)", ""},
     {"patches", "K", "number of patches", "165"},
     {"modes", "M", "PCA modes per patch", "5"},
     {"subdivide", "L", "Catmull-Clark refinements of the face before modelling (each ~4x vertices)", "0"},
     {"sample-stride", "N",
      "one anatomical sample site per N corpus vertices over bone, spread evenly (each weighs the skin it stands for)",
      "8"},
     {"holdout", "H", "keep the last H subjects out of the model (for facesculpt eval)", "0"},
     {"seed", "S", "seed of the patch layout", "1"},
     {"band", "B", "patch overlap width, relative to the mean patch radius (0.05-3)", "0.5"},
     {"mouth-corner-band", "B", "the overlap width of the patches at the mouth corners, where the lips meet (0.05-3)",
      "1.0"},
     {"mouth-corner-radius", "R", "those patches: their core's centre within R mm of a mouth corner (0: none)", "15"},
     {"bone-point-subspace", "",
      "the anatomical subspace also moves the samples' bone points (the skin may then leave the bone the user set)",
      ""},
     {"asymmetric", "",
      "train on the subjects alone, not also their mirror images, on a layout that is not mirror-symmetric", ""},
     {"threads", "N", "worker threads", "2"},
     {"force", "", "replace MODEL if it exists", ""},
     {"quiet", "", "no progress on stderr", ""}}};

}  // namespace

int run_build(int argc, char** argv) {
  auto args = Args::parse(kBuild, argc, argv, 2);
  if (!args) return std::fprintf(stderr, "%s\n", args.error().c_str()), 2;
  if (args->help()) return std::printf("%s", help_text(kBuild).c_str()), 0;
  if (!args->has("corpus") || !args->has("out"))
    return std::fprintf(stderr, "facesculpt build: --corpus DIR and --out MODEL are required\n"), 2;
  BuildOptions opt;
  struct IntOpt {
    const char* name;
    long lo, hi;
    int* dst;
  } ints[] = {{"patches", 1, 100000, &opt.patches},  {"modes", 1, 1000, &opt.modes},
              {"subdivide", 0, 3, &opt.subdivide},   {"sample-stride", 1, 64, &opt.sample_stride},
              {"holdout", 0, 1000000, &opt.holdout}, {"threads", 1, 64, &opt.threads}};
  for (auto& o : ints) {
    auto v = args->get_int(o.name, o.lo, o.hi);
    if (!v) return std::fprintf(stderr, "%s\n", v.error().c_str()), 2;
    *o.dst = static_cast<int>(*v);
  }
  auto seed = args->get_int("seed", 0, std::numeric_limits<long>::max());
  if (!seed) return std::fprintf(stderr, "%s\n", seed.error().c_str()), 2;
  opt.seed = static_cast<uint64_t>(*seed);
  opt.symmetric = !args->flag("asymmetric");
  opt.bone_point_subspace = args->flag("bone-point-subspace");
  auto band = args->get_double("band", 0.05, 3.0);
  if (!band) return std::fprintf(stderr, "%s\n", band.error().c_str()), 2;
  opt.band = *band;
  auto corner_band = args->get_double("mouth-corner-band", 0.05, 3.0);
  if (!corner_band) return std::fprintf(stderr, "%s\n", corner_band.error().c_str()), 2;
  opt.mouth_corner_band = *corner_band;
  auto corner_radius = args->get_double("mouth-corner-radius", 0.0, 100.0);
  if (!corner_radius) return std::fprintf(stderr, "%s\n", corner_radius.error().c_str()), 2;
  opt.mouth_corner_radius = *corner_radius;
  const std::filesystem::path out = args->get("out");
  std::error_code ec;
  if (std::filesystem::exists(out, ec) && !args->flag("force"))
    return std::fprintf(stderr, "facesculpt build: %s already exists (use --force to replace it)\n",
                        out.string().c_str()),
           1;
  if (!out.parent_path().empty() && !std::filesystem::is_directory(out.parent_path(), ec))
    return std::fprintf(stderr, "facesculpt build: cannot write %s: directory %s does not exist\n",
                        out.string().c_str(), out.parent_path().string().c_str()),
           1;
  const bool quiet = args->flag("quiet");
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  if (!quiet) std::fprintf(stderr, "build: reading corpus %s\n", args->get("corpus").c_str());
  auto corpus = read_corpus(args->get("corpus"));
  if (!corpus) return std::fprintf(stderr, "facesculpt build: %s\n", corpus.error().c_str()), 1;
  if (!quiet)
    opt.progress = [&](const std::string& s) { std::fprintf(stderr, "build: [%6.1f s] %s\n", elapsed(), s.c_str()); };
  auto model = build_model(*corpus, opt);
  if (!model) return std::fprintf(stderr, "facesculpt build: %s\n", model.error().c_str()), 1;
  auto st = save_model(*model, out);
  if (!st) return std::fprintf(stderr, "facesculpt build: %s\n", st.error().c_str()), 1;
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  std::printf(
      "build: %s: %zu vertices, %zu patches x %d modes, %zu anatomical samples, %zu training + %zu held-out "
      "subjects%s; %.1f s, peak memory %.0f MiB\n",
      out.string().c_str(), model->mean_face.size(), model->patches.size(), model->modes, model->samples.size(),
      model->training_ids.size(), model->holdout_ids.size(),
      model->patch_mirror.empty() ? "" : " and their mirror images", elapsed(), ru.ru_maxrss / 1024.0);
  return 0;
}

}  // namespace facesculpt::cli
