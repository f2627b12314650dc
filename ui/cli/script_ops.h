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

// The ops of the script file `path` ({"version": 1, "ops": [...]}), every one checked against
// `model`; errors start "script PATH: ".
Result<nlohmann::json> read_script(const std::string& path, const Model& model);

// Sessions (docs/script.md): the model file's identity and every op so far.
std::string model_identity(const std::string& model_path);  // FNV-1a of the file, hex
std::string face_hash(const std::vector<Vec3>& face);        // FNV-1a of the coordinates, hex
struct Session {
  uint64_t seed = 1;
  std::string face;  // the face's hash when saved
  nlohmann::json ops = nlohmann::json::array();
};
// Refuses anything but a version-1 session made with the model `model_id`.
Result<Session> read_session(const std::string& path, const std::string& model_id);
Status write_session(const std::string& path, const std::string& model_id, const Session& s, const std::string& backend);

}  // namespace facesculpt::cli
