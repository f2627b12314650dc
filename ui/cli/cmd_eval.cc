#include <cstdio>

#include <nlohmann/json.hpp>

#include "args.h"
#include "commands.h"
#include "eval/evaluation.h"
#include "model/model_io.h"

namespace facesculpt::cli {
namespace {

const Command kEval = {
    "eval",
    "On the model's held-out subjects (build --holdout), how well faces it has never seen are\n"
    "reproduced from targets on every vertex (dense), at the landmarks, and at 50 random vertices,\n"
    "beside a global PCA model, Laplacian editing of the mean face, and the ALM without E_A.\n"
    "RMS over all face vertices, in mm. See docs/quality.md.",
    "--model MODEL --corpus DIR [--json]",
    {{"model", "MODEL", "model file (built with --holdout H)", ""},
     {"corpus", "DIR", "the corpus the model was built from", ""},
     {"json", "", "one JSON object per line", ""},
     {"quiet", "", "no progress on stderr", ""}}};

}  // namespace

int run_eval(int argc, char** argv) {
  auto args = Args::parse(kEval, argc, argv, 2);
  if (!args) return std::fprintf(stderr, "%s\n", args.error().c_str()), 2;
  if (args->help()) return std::printf("%s", help_text(kEval).c_str()), 0;
  if (!args->has("model") || !args->has("corpus"))
    return std::fprintf(stderr, "facesculpt eval: --model MODEL and --corpus DIR are required\n"), 2;
  auto model = load_model(args->get("model"));
  if (!model) return std::fprintf(stderr, "facesculpt eval: %s\n", model.error().c_str()), 1;
  auto corpus = read_corpus(args->get("corpus"));
  if (!corpus) return std::fprintf(stderr, "facesculpt eval: %s\n", corpus.error().c_str()), 1;
  const bool quiet = args->flag("quiet");
  auto rows = evaluate_model(*model, *corpus, [&](const std::string& s) {
    if (!quiet) std::fprintf(stderr, "eval: %s\n", s.c_str());
  });
  if (!rows) return std::fprintf(stderr, "facesculpt eval: %s\n", rows.error().c_str()), 1;
  if (!args->flag("json")) std::printf("%-16s %-10s %8s %12s %12s\n", "method", "task", "subjects", "rms mm mean", "rms mm max");
  for (const auto& r : *rows) {
    if (args->flag("json"))
      std::printf("%s\n", nlohmann::ordered_json{{"method", r.method}, {"task", r.task}, {"subjects", r.subjects},
                                                  {"rms_mm_mean", r.rms_mm_mean}, {"rms_mm_max", r.rms_mm_max}}
                              .dump()
                              .c_str());
    else
      std::printf("%-16s %-10s %8d %12.3f %12.3f\n", r.method.c_str(), r.task.c_str(), r.subjects, r.rms_mm_mean,
                  r.rms_mm_max);
  }
  return 0;
}

}  // namespace facesculpt::cli
