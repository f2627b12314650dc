#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "args.h"
#include "commands.h"
#include "eval/edit_sequences.h"
#include "eval/evaluation.h"
#include "model/model_io.h"

namespace facesculpt::cli {
namespace {

const Command kEval = {
    "eval",
    "On the model's held-out subjects (build --holdout), how well faces it has never seen are\n"
    "reproduced from targets on every vertex (dense), at the landmarks, and at 50 random vertices,\n"
    "beside a global PCA model, Laplacian editing of the mean face, and the ALM without E_A.\n"
    "RMS over all face vertices, in mm. With --sequences, also (or, without --corpus, only)\n"
    "seeded random sequences of ordinary edits, and the folds and bones through the skin they\n"
    "leave. See docs/quality.md.",
    "--model MODEL --corpus DIR [--train-sizes N,N,...,all] [--bone-rounds N] [--edits] [--sequences N [--ops K] "
    "[--seed S] [--trace]] [--json]",
    {{"model", "MODEL", "model file (built with --holdout H)", ""},
     {"corpus", "DIR", "the corpus the model was built from", ""},
     {"train-sizes", "LIST", "the learning curve: models (and baselines) from the first N training subjects, then all",
      ""},
     {"bone-rounds", "N",
      "joint solves of skin and bones for alm_inferred_bones, each linearizing the bones again (the editor's 1; at "
      "most 50)",
      "1"},
     {"edits", "", "also edit plausibility: drags from held-out faces, their distance from the face space", ""},
     {"sequences", "N",
      "N seeded random sequences of ordinary edits (drags, sliders, bone modes, jaw moves, symmetry) on the CPU "
      "reference",
      ""},
     {"ops", "K", "ops per sequence", "12"},
     {"seed", "S", "sequence i draws from seed S + i", "1"},
     {"trace", "", "with --sequences, every op of every sequence and what it left", ""},
     {"json", "", "one JSON object per line", ""},
     {"quiet", "", "no progress on stderr", ""}}};

// The sequences' table (or JSON lines), then a summary line; 1 where an op failed.
int print_sequences(const Model& model, const EditSequenceOptions& options, bool quiet, bool json, bool trace) {
  auto say = [&](const std::string& s) {
    if (!quiet) std::fprintf(stderr, "eval: %s\n", s.c_str());
  };
  auto figures = edit_sequences(model, options, nullptr, say);
  if (!figures) return std::fprintf(stderr, "facesculpt eval: %s\n", figures.error().c_str()), 1;
  int folded = 0, most = 0, failed = 0, back = 0, most_back = 0;
  double least = 1;
  if (!json)
    std::printf("%-6s %4s %7s %-44s %9s %7s %-44s %10s %s\n", "seed", "ops", "turned", "most turned at", "worst cos",
                "folded", "most folded at", "under skin", "least at");
  for (const EditSequenceFigure& f : *figures) {
    folded += f.most_turned > 0;
    most = std::max(most, f.most_turned);
    back += f.most_folded > 0;
    most_back = std::max(most_back, f.most_folded);
    least = std::min(least, f.under_skin);
    failed += !f.error.empty();
    if (json) {
      nlohmann::ordered_json j{{"seed", f.seed},
                               {"ops", f.ops},
                               {"most_turned", f.most_turned},
                               {"turned_at", f.turned_at},
                               {"worst_cos", f.worst_cos},
                               {"most_folded", f.most_folded},
                               {"folded_at", f.folded_at},
                               {"under_skin", f.under_skin},
                               {"under_skin_at", f.under_skin_at}};
      if (trace) j["steps"] = f.steps;
      if (!f.error.empty()) j["error"] = f.error;
      std::printf("%s\n", j.dump().c_str());
    } else {
      std::printf("%-6llu %4d %7d %-44s %9.3f %7d %-44s %9.2f%% %s%s%s\n", (unsigned long long)f.seed, f.ops,
                  f.most_turned, f.turned_at.empty() ? "-" : f.turned_at.c_str(), f.worst_cos, f.most_folded,
                  f.folded_at.empty() ? "-" : f.folded_at.c_str(), 100 * f.under_skin, f.under_skin_at.c_str(),
                  f.error.empty() ? "" : "  error: ", f.error.c_str());
      if (trace)
        for (const std::string& step : f.steps) std::printf("    %s\n", step.c_str());
    }
  }
  if (!json)
    std::printf(
        "sequences: %d of %zu left triangles turned over against the mean face (at most %d after one op), %d folded "
        "back onto the face (at most %d); bones under the skin at least %.2f%%\n",
        folded, figures->size(), most, back, most_back, 100 * least);
  return failed ? 1 : 0;
}

}  // namespace

int run_eval(int argc, char** argv) {
  auto args = Args::parse(kEval, argc, argv, 2);
  if (!args) return std::fprintf(stderr, "%s\n", args.error().c_str()), 2;
  if (args->help()) return std::printf("%s", help_text(kEval).c_str()), 0;
  if (!args->has("model") || (!args->has("corpus") && !args->has("sequences")))
    return std::fprintf(stderr, "facesculpt eval: --model MODEL and --corpus DIR (or --sequences N) are required\n"), 2;
  EditSequenceOptions seq;
  if (args->has("sequences")) {
    auto n = args->get_int("sequences", 1, 100000);
    if (!n) return std::fprintf(stderr, "%s\n", n.error().c_str()), 2;
    auto k = args->get_int("ops", 1, 100000);
    if (!k) return std::fprintf(stderr, "%s\n", k.error().c_str()), 2;
    auto s = args->get_int("seed", 0, std::numeric_limits<long>::max());
    if (!s) return std::fprintf(stderr, "%s\n", s.error().c_str()), 2;
    seq.sequences = int(*n);
    seq.ops = int(*k);
    seq.seed = uint64_t(*s);
  }
  auto model = load_model(args->get("model"));
  if (!model) return std::fprintf(stderr, "facesculpt eval: %s\n", model.error().c_str()), 1;
  const bool quiet = args->flag("quiet");
  if (!args->has("corpus")) return print_sequences(*model, seq, quiet, args->flag("json"), args->flag("trace"));
  auto corpus = read_corpus(args->get("corpus"));
  if (!corpus) return std::fprintf(stderr, "facesculpt eval: %s\n", corpus.error().c_str()), 1;
  std::vector<int> sizes;
  if (args->has("train-sizes")) {
    std::stringstream list(args->get("train-sizes"));
    for (std::string item; std::getline(list, item, ',');) {
      char* end = nullptr;
      const long n = item == "all" ? long(model->training_ids.size()) : std::strtol(item.c_str(), &end, 10);
      if (item != "all" && (item.empty() || *end != '\0' || n < 2 || n > 1000000))
        return std::fprintf(stderr, "facesculpt eval: --train-sizes: '%s' is not a count >= 2 or 'all'\n",
                            item.c_str()),
               2;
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
  return args->has("sequences") ? print_sequences(*model, seq, quiet, args->flag("json"), args->flag("trace")) : 0;
}

}  // namespace facesculpt::cli
