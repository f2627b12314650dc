#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <numeric>

#include "args.h"
#include "commands.h"
#include "model/model_io.h"

namespace facesculpt::cli {
namespace {

const Command kInfo = {"info",
                       "Prints a model's figures (one JSON object with --json).",
                       "MODEL [--json]",
                       {{"json", "", "one JSON object on stdout", ""}}};

nlohmann::ordered_json stats(const std::vector<double>& x) {
  double lo = 1e300, hi = -1e300, sum = 0;
  for (double v : x) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    sum += v;
  }
  return {{"mean", x.empty() ? 0 : sum / x.size()}, {"min", x.empty() ? 0 : lo}, {"max", x.empty() ? 0 : hi}};
}

}  // namespace

nlohmann::ordered_json model_info(const Model& m) {
  std::vector<double> captured, sizes;
  std::vector<int> cover(m.mean_face.size(), 0);
  for (const Patch& p : m.patches) {
    captured.push_back(p.variance_captured);
    sizes.push_back(static_cast<double>(p.vertices.size()));
    for (int v : p.vertices) cover[v]++;
  }
  nlohmann::ordered_json j;
  j["format_version"] = Model::kFormatVersion;
  j["vertices"] = m.mean_face.size();
  j["faces"] = m.faces.size();
  j["patches"] = m.patches.size();
  j["modes"] = m.modes;
  j["subdivisions"] = m.subdivisions;
  j["patch_variance_captured"] = stats(captured);
  j["vertices_per_patch"] = stats(sizes);
  j["overlap_vertices"] = std::count_if(cover.begin(), cover.end(), [](int c) { return c >= 2; });
  j["anatomical_samples"] = m.samples.size();
  std::vector<double> sample_weights;
  for (const AnatomicalSample& a : m.samples) sample_weights.push_back(a.weight);
  j["anatomical_sample_weight"] = stats(sample_weights);  // docs/design.md#anatomy-weight
  j["anatomical_area_mm2"] = std::accumulate(sample_weights.begin(), sample_weights.end(), 0.0) * kAnatomyUnitArea;
  j["skull_vertices"] = m.skull.mean.size();
  j["jaw_vertices"] = m.jaw.mean.size();
  j["bone_modes"] = {{"skull", m.skull.modes.cols()}, {"jaw", m.jaw.modes.cols()}};
  nlohmann::ordered_json sem = nlohmann::ordered_json::object();
  for (const auto& d : m.semantics) sem[d.name] = {{"unit", d.unit}, {"range", {d.lo, d.hi}}};
  j["semantic_features"] = sem;
  nlohmann::ordered_json ex = nlohmann::ordered_json::array();
  for (const Expression& e : m.expressions) ex.push_back(e.name);
  j["expressions"] = ex;
  nlohmann::ordered_json lm = nlohmann::ordered_json::object();
  for (const auto& [name, v] : m.landmarks) lm[name] = v;
  j["landmarks"] = lm;
  j["holdout_ids"] = m.holdout_ids;
  j["corpus_subjects"] = m.training_ids.size() + m.holdout_ids.size();
  j["training_subjects"] = m.training_ids.size();
  return j;
}

int run_info(int argc, char** argv) {
  auto args = Args::parse(kInfo, argc, argv, 2);
  if (!args) return std::fprintf(stderr, "%s\n", args.error().c_str()), 2;
  if (args->help()) return std::printf("%s", help_text(kInfo).c_str()), 0;
  if (args->positional().size() != 1) return std::fprintf(stderr, "facesculpt info: give one MODEL file\n"), 2;
  auto m = load_model(args->positional()[0]);
  if (!m) return std::fprintf(stderr, "facesculpt info: %s\n", m.error().c_str()), 1;
  auto j = model_info(*m);
  if (args->flag("json")) {
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf("model %s (format %d)\n", args->positional()[0].c_str(), Model::kFormatVersion);
  std::printf("  face: %zu vertices, %zu faces (%d subdivisions)\n", m->mean_face.size(), m->faces.size(),
              m->subdivisions);
  std::printf("  patches: %zu x %d modes; vertices per patch %.0f (%.0f-%.0f); %d vertices in 2+ patches\n",
              m->patches.size(), m->modes, j["vertices_per_patch"]["mean"].get<double>(),
              j["vertices_per_patch"]["min"].get<double>(), j["vertices_per_patch"]["max"].get<double>(),
              j["overlap_vertices"].get<int>());
  std::printf("  variance captured per patch: mean %.3f, min %.3f, max %.3f\n",
              j["patch_variance_captured"]["mean"].get<double>(), j["patch_variance_captured"]["min"].get<double>(),
              j["patch_variance_captured"]["max"].get<double>());
  std::printf("  anatomical samples: %zu over %.0f cm^2 of skin; weight per sample mean %.2f (%.2f-%.2f)\n",
              m->samples.size(), j["anatomical_area_mm2"].get<double>() / 100,
              j["anatomical_sample_weight"]["mean"].get<double>(), j["anatomical_sample_weight"]["min"].get<double>(),
              j["anatomical_sample_weight"]["max"].get<double>());
  std::printf("  skull: %zu vertices, %ld modes; jaw: %zu vertices, %ld modes\n", m->skull.mean.size(),
              static_cast<long>(m->skull.modes.cols()), m->jaw.mean.size(), static_cast<long>(m->jaw.modes.cols()));
  for (const auto& d : m->semantics)
    std::printf("  semantic %-10s %8.2f .. %-8.2f %s\n", d.name.c_str(), d.lo, d.hi, d.unit.c_str());
  if (!m->expressions.empty())
    std::printf("  expressions: %zu (ARKit names, %s .. %s)\n", m->expressions.size(),
                m->expressions.front().name.c_str(), m->expressions.back().name.c_str());
  std::printf("  subjects: %zu training, %zu held out\n", m->training_ids.size(), m->holdout_ids.size());
  return 0;
}

}  // namespace facesculpt::cli
