// How well a model reproduces faces it has never seen (the held-out subjects of `build
// --holdout`), beside baselines built from the same training subjects (docs/quality.md).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "model/corpus_reader.h"
#include "model/model.h"
#include "result.h"

namespace facesculpt {

struct EvalRow {
  std::string method;  // alm, alm_inferred_bones, alm_no_anatomy, global_pca, laplacian; for bones:
                       // mean_bones, inferred_bones
  std::string task;    // dense, landmarks, random50; for bones: skull_from_TASK, jaw_from_TASK
  int subjects = 0;
  double rms_mm_mean = 0, rms_mm_max = 0;  // RMS over all face (or bone) vertices, per subject
  int train_size = 0;  // training subjects of the model (and of the baselines)
};

// `corpus` must be the one the model was built from (training and held-out ids resolve there).
Result<std::vector<EvalRow>> evaluate_model(const Model& model, const CorpusData& corpus,
                                            const std::function<void(const std::string&)>& progress = {});

// The learning curve: for each N of `sizes` below the model's training count, a model built as
// `model` was (patches, modes, subdivisions, seed) from its first N training subjects, and
// evaluate_model of it (the baselines from the same N) on the same held-out subjects; then
// `model` itself. Sizes are ascending; one at or above the training count stands for all.
Result<std::vector<EvalRow>> learning_curve(const Model& model, const CorpusData& corpus, const std::vector<int>& sizes,
                                            const std::function<void(const std::string&)>& progress = {});

}  // namespace facesculpt
