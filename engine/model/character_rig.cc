#include "model/character_rig.h"

#include <algorithm>

namespace facesculpt {

double makehuman_age_parameter(double years) {
  if (years < 11) return 0.1875 * std::max(0.0, years - 1) / 10;
  if (years < 25) return 0.1875 + 0.3125 * (years - 11) / 14;
  return std::min(1.0, 0.5 + 0.5 * (years - 25) / 65);
}

std::array<double, 4> makehuman_age_weights(double a) {
  const double knots[4] = {0, 0.1875, 0.5, 1};
  std::array<double, 4> w{};
  for (int k = 0; k < 3; ++k)
    if (a >= knots[k] && a <= knots[k + 1]) {
      double t = (a - knots[k]) / (knots[k + 1] - knots[k]);
      w[k] = 1 - t;
      w[k + 1] = t;
      break;
    }
  return w;
}

std::array<double, 3> makehuman_body_weight_weights(double w) {
  const double lo = std::max(0.0, 1 - 2 * w), hi = std::max(0.0, 2 * w - 1);
  return {lo, 1 - lo - hi, hi};
}

std::array<double, 3> ethnic_mix(const CharacterLabels& l) {
  std::array<double, 3> e{};
  double sum = 0;
  for (int k = 0; k < 3; ++k) sum += e[k] = std::max(0.0, l.ethnic[k]);
  for (int k = 0; k < 3; ++k) e[k] = sum > 0 ? e[k] / sum : 1.0 / 3;
  return e;
}

std::vector<double> macro_weights(const CharacterRig& rig, const CharacterLabels& l) {
  const std::array<double, 4> aw = makehuman_age_weights(makehuman_age_parameter(l.age));
  const double g = std::clamp(l.gender, 0.0, 1.0);
  const double gw[2] = {1 - g, g};
  const std::array<double, 3> e = ethnic_mix(l);
  const double w = std::clamp(0.5 + rig.weight_per_bmi * (l.bmi - rig.reference_bmi), 0.0, 1.0);
  const std::array<double, 3> ww = makehuman_body_weight_weights(w);
  std::vector<double> out;
  out.reserve(rig.macro.size());
  for (const MacroTarget& t : rig.macro)
    out.push_back(gw[t.gender] * aw[t.age] * (t.ethnicity >= 0 ? e[t.ethnicity] : ww[t.body_weight]));
  return out;
}

void shaped_body(const CharacterRig& rig, const std::vector<double>& weights, std::vector<Vec3>* V,
                 std::vector<Vec3>* J) {
  *V = rig.body;
  *J = rig.joints;
  for (size_t t = 0; t < rig.macro.size(); ++t) {
    const double w = weights[t];
    if (w == 0) continue;
    const MacroTarget& m = rig.macro[t];
    for (size_t k = 0; k < m.vertex.size(); ++k) (*V)[m.vertex[k]] += w * m.delta[k];
    for (size_t j = 0; j < m.joint_delta.size() && j < J->size(); ++j) (*J)[j] += w * m.joint_delta[j];
  }
}

int bone_index(const CharacterRig& rig, const std::string& name) {
  for (size_t b = 0; b < rig.bones.size(); ++b)
    if (rig.bones[b].name == name) return static_cast<int>(b);
  return -1;
}

}  // namespace facesculpt
