#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <sstream>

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
    "--model MODEL --corpus DIR [--train-sizes N,N,...,all] [--bone-rounds N] [--edits] [--json]",
    {{"model", "MODEL", "model file (built with --holdout H)", ""},
     {"corpus", "DIR", "the corpus the model was built from", ""},
     {"train-sizes", "LIST", "the learning curve: models (and baselines) from the first N training subjects, then all", ""},
     {"bone-rounds", "N", "joint solves of skin and bones for alm_inferred_bones, each linearizing the bones again (the editor's 1; at most 50)", "1"},
     {"edits", "", "also edit plausibility: drags from held-out faces, their distance from the face space", ""},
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
  std::vector<int> sizes;
  if (args->has("train-sizes")) {
    std::stringstream list(args->get("train-sizes"));
    for (std::string item; std::getline(list, item, ',');) {
      char* end = nullptr;
      const long n = item == "all" ? long(model->training_ids.size()) : std::strtol(item.c_str(), &end, 10);
      if (item != "all" && (item.empty() || *end != '\0' || n < 2 || n > 1000000))
        return std::fprintf(stderr, "facesculpt eval: --train-sizes: '%s' is not a count >= 2 or 'all'\n", item.c_str()), 2;
      sizes.push_back(int(n));
    }
    if (sizes.empty() || !std::is_sorted(sizes.begin(), sizes.end()) ||
        std::adjacent_find(sizes.begin(), sizes.end()) != sizes.end())
      return std::fprintf(stderr, "facesculpt eval: --train-sizes must be ascending, e.g. 10,20,40,all\n"), 2;
  }
  int rounds = kJointRounds;
  if (args->has("bone-rounds")) {
    const std::string v = args->get("bone-rounds");
    char* end = nullptr;
    const long n = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || n < 1 || n > kMaxEvalBoneRounds)
      return std::fprintf(stderr, "facesculpt eval: --bone-rounds: '%s' is not a count from 1 to %d\n", v.c_str(),
                          kMaxEvalBoneRounds),
             2;
    rounds = int(n);
  }
  auto say = [&](const std::string& s) {
    if (!quiet) std::fprintf(stderr, "eval: %s\n", s.c_str());
  };
  auto rows = sizes.empty() ? evaluate_model(*model, *corpus, say, rounds)
                            : learning_curve(*model, *corpus, sizes, say, rounds);
  if (rows && args->flag("edits")) {
    auto edits = edit_plausibility(*model, *corpus, say);
    if (!edits) return std::fprintf(stderr, "facesculpt eval: %s\n", edits.error().c_str()), 1;
    rows->insert(rows->end(), edits->begin(), edits->end());
  }
  if (!rows) return std::fprintf(stderr, "facesculpt eval: %s\n", rows.error().c_str()), 1;
  if (!args->flag("json"))
    std::printf("%-18s %-20s %8s %6s %12s %12s %6s\n", "method", "task", "subjects", "train", "rms mm mean",
                "rms mm max", "reach");
  for (const auto& r : *rows) {
    if (args->flag("json")) {
      nlohmann::ordered_json j{{"method", r.method},           {"task", r.task},
                               {"subjects", r.subjects},       {"train_size", r.train_size},
                               {"rms_mm_mean", r.rms_mm_mean}, {"rms_mm_max", r.rms_mm_max}};
      if (r.reach >= 0) j["reach"] = r.reach;
      std::printf("%s\n", j.dump().c_str());
    } else {
      std::printf("%-18s %-20s %8d %6d %12.3f %12.3f", r.method.c_str(), r.task.c_str(), r.subjects, r.train_size,
                  r.rms_mm_mean, r.rms_mm_max);
      std::printf(r.reach >= 0 ? " %6.2f\n" : "\n", r.reach);
    }
  }
  return 0;
}

}  // namespace facesculpt::cli
