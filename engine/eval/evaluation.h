// How well a model reproduces faces it has never seen (the held-out subjects of `build
// --holdout`), beside baselines built from the same training subjects (docs/quality.md).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "model/corpus_reader.h"
#include "model/model.h"
#include "result.h"
#include "solver/bone_fit.h"

namespace facesculpt {

struct EvalRow {
  std::string method;  // alm, alm_inferred_bones, alm_no_anatomy, global_pca, laplacian; for bones:
                       // mean_bones, inferred_bones
  std::string task;    // dense, landmarks, random50; for bones: skull_from_TASK, jaw_from_TASK
  int subjects = 0;
  double rms_mm_mean = 0, rms_mm_max = 0;  // RMS over all face (or bone) vertices, per subject
  int train_size = 0;                      // training subjects of the model (and of the baselines)
  // Edit rows: how far the dragged point went along the drag, as a fraction of it, mean over
  // subjects (< 0: not an edit row).
  double reach = -1;
};

// Rounds of bone inference for alm_inferred_bones (solve_with_bones' linearizations); by
// default the editor's bones_follow, kJointRounds (docs/quality.md#bones).
inline constexpr int kMaxEvalBoneRounds = 50;

// `corpus` must be the one the model was built from (training and held-out ids resolve there).
// `bone_rounds` 1..kMaxEvalBoneRounds.
Result<std::vector<EvalRow>> evaluate_model(const Model& model, const CorpusData& corpus,
                                            const std::function<void(const std::string&)>& progress = {},
                                            int bone_rounds = kJointRounds);

// Edit plausibility: from each held-out face, the editor's drag (its region, holds and handle
// weight) of the nose tip, chin, cheek, mouth corner and upper lip by 5-8 mm, by the ALM (from
// the face's own parameters and bones fitted to its skin, E_A released in the region), the global
// PCA and Laplacian editing of the face. Rows (task edit_NAME): rms_mm_* how far the edit moved
// the face off the space of real faces (the RMS residual after projection onto all the corpus'
// subjects' faces, minus the face's own), reach the fraction of the drag the point made.
Result<std::vector<EvalRow>> edit_plausibility(const Model& model, const CorpusData& corpus,
                                               const std::function<void(const std::string&)>& progress = {});

// The learning curve: for each N of `sizes` below the model's training count, a model built as
// `model` was (patches, modes, subdivisions, seed) from its first N training subjects, and
// evaluate_model of it (the baselines from the same N) on the same held-out subjects; then
// `model` itself. Sizes are ascending; one at or above the training count stands for all.
Result<std::vector<EvalRow>> learning_curve(const Model& model, const CorpusData& corpus, const std::vector<int>& sizes,
                                            const std::function<void(const std::string&)>& progress = {},
                                            int bone_rounds = kJointRounds);

}  // namespace facesculpt
