// Anatomical sanity of a corpus, measured: are the bones inside the skin, how thick is the
// soft tissue at the landmarks (beside published means), does it grow with BMI, and does any
// skin fold?
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "corpus/corpus_builder.h"

namespace facesculpt {

struct SubjectSanity {
  std::string id;
  int bone_vertices = 0;
  int bone_vertices_pushed = 0;             // moved by the generator's collision push
  int bone_vertices_inside = 0;             // inside the skin, openings zipped shut (ClosedSkin)
  std::map<std::string, double> thickness;  // landmark -> mm (skin landmark to nearest bone)
  FoldRelaxation relaxed;                   // what the generator's fold relaxation did
  int triangles_turned = 0;                 // against the corpus' mean (mesh_folds.h)
  int triangles_folded = 0;                 // folded back, and not on the corpus' mean
};

struct CorpusSanity {
  std::vector<SubjectSanity> subjects;
  std::map<std::string, double> published;  // landmark -> mm
  double min_inside_fraction = 0;
  int subjects_all_inside = 0;
  double thickness_bmi_correlation = 0;                        // Pearson, mean relative thickness vs BMI
  int subjects_relaxed = 0;                                    // subjects the fold relaxation changed
  double median_relaxation_mm = 0, largest_relaxation_mm = 0;  // over those, largest vertex move
  int subjects_turned = 0, most_turned = 0;                    // subjects with triangles turned, most in one
  int subjects_folded = 0, most_folded = 0;                    // the same for triangles folded back
};

CorpusSanity measure_corpus(const Corpus& corpus, const std::map<std::string, double>& published, int threads,
                            const Progress& progress);

nlohmann::ordered_json sanity_json(const CorpusSanity& sanity);

}  // namespace facesculpt
