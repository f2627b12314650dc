#include "editor/edit_mode.h"

namespace facesculpt {

const char* mode_name(EditMode m) {
  switch (m) {
    case EditMode::kDirect: return "direct";
    case EditMode::kSemantic: return "semantic";
    case EditMode::kAnatomical: return "anatomical";
  }
  return "?";
}

Result<EditMode> parse_mode(const std::string& name) {
  if (name == "direct") return EditMode::kDirect;
  if (name == "semantic") return EditMode::kSemantic;
  if (name == "anatomical") return EditMode::kAnatomical;
  return fail("unknown mode '" + name + "' (direct, semantic, anatomical)");
}

EnergyWeights mode_weights(EditMode m) {
  switch (m) {
    case EditMode::kDirect: return {10, 30, 0.8, 500, 1e-3};
    case EditMode::kSemantic: return {0, 20, 2.2, 1000, 1e-3};
    case EditMode::kAnatomical: return {0, 0, 0.85, 50, 1e-3};
  }
  return {};
}

}  // namespace facesculpt
