// The ops of a sculpt script (docs/script.md): checked against a model before anything runs,
// then applied to an Editor. Shared by `facesculpt sculpt` and the studio's --script.
#pragma once

#include <nlohmann/json.hpp>

#include "editor/editor.h"

namespace facesculpt::cli {

class OpRunner {
 public:
  explicit OpRunner(const Model& model) : model_(model) {}
  // Checks op `i`: unknown ops or fields, missing fields, NaN/Inf, unknown landmarks, indices
  // out of range; the message names the op index.
  Status check(size_t i, const nlohmann::json& op) const { return run(i, op, nullptr); }
  Result<OpReport> apply(size_t i, const nlohmann::json& op, Editor* e) const;

 private:
  Status run(size_t i, const nlohmann::json& op, Editor* e, OpReport* rep = nullptr) const;
  const Model& model_;
};

}  // namespace facesculpt::cli
