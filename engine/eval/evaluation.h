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
  std::string method;  // alm, alm_no_anatomy, global_pca, laplacian
  std::string task;    // dense, landmarks, random50
  int subjects = 0;
  double rms_mm_mean = 0, rms_mm_max = 0;  // RMS over all face vertices, per subject
};

// `corpus` must be the one the model was built from (training and held-out ids resolve there).
Result<std::vector<EvalRow>> evaluate_model(const Model& model, const CorpusData& corpus,
                                            const std::function<void(const std::string&)>& progress = {});

}  // namespace facesculpt
