// The generator's draws for one subject: labels (age, gender, ethnicity mix, BMI) and the
// weight of every morph target, deterministic for (seed, subject index).
#pragma once

#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "corpus/makehuman_head.h"
#include "model/character_rig.h"
#include "result.h"

namespace facesculpt {

enum class Ethnicity { african = 0, asian = 1, caucasian = 2 };
const char* ethnicity_name(int e);

// A slider of MakeHuman's modelling modifiers: one target (weight in [0, 1]) or a pair
// (negative values weigh the `lo` target, positive the `hi` one).
struct Slider {
  std::string name;      // e.g. "nose/nose-hump" or "cheek/l-cheek-bones"
  std::string pair_key;  // left/right sliders share a key so both sides draw one value
  int lo = -1, hi = -1;  // indices into TargetCatalog::targets
  bool bone_driven = false;
};

struct TargetCatalog {
  std::vector<MorphTarget> targets;
  std::vector<bool> bone_driven;  // #targets: does this target move the bones?
  std::vector<Slider> detail;     // random face-detail sliders
  std::vector<int> asymmetry;     // single-weight asym targets
  struct BmiSlider {
    int slider;
    double above, below;
  };
  std::vector<Slider> bmi_sliders;  // fat and volume, driven by BMI, soft tissue
  std::vector<BmiSlider> bmi_gain;
  // macro[ethnicity][gender 0 female, 1 male][age 0 baby .. 3 old]
  std::array<std::array<std::array<int, 4>, 2>, 3> macro{};
  // universal[gender][age][weight 0 min, 1 average, 2 max], average muscle. Each is split in
  // two targets: its similarity part (head size and placement, moves bone) at [..][0] and the
  // rest (soft tissue) at [..][1].
  std::array<std::array<std::array<std::array<int, 2>, 3>, 4>, 2> universal{};
  nlohmann::json config;  // assets/stand_in_corpus.json
};

// Loads every target the generator uses (macro, face detail, asymmetry) for the crop.
Result<TargetCatalog> load_catalog(const std::filesystem::path& data_dir, const MakeHumanHead& head,
                                   const nlohmann::json& config);

struct SubjectLabels {
  std::string id;  // "s0001"
  double age = 0;  // years
  bool male = false;
  double gender = 0;               // MakeHuman gender value in [0, 1] (1 male)
  std::array<double, 3> ethnic{};  // african, asian, caucasian weights (sum 1)
  int dominant = 0;                // the labelled ethnicity
  double bmi = 0;                  // kg/m^2
};

struct SubjectDraw {
  SubjectLabels labels;
  std::vector<double> weights;  // #targets
  double thickness_factor = 0;  // relative soft-tissue thickness change
};

SubjectDraw draw_subject(const TargetCatalog& catalog, uint64_t seed, int index);

// Subject `index`'s weights of `count` ICT identity modes, each N(0, sd^2), from a stream of its
// own (so adding them leaves every other draw of the subject as it was).
std::vector<double> draw_identity_weights(uint64_t seed, int index, int count, double sd);

// The label-driven parts of the weights, added to `weights` (#targets): the macro mix
// (ethnicity x gender x age, and the universal body-weight targets) and the BMI-driven fat and
// volume targets. Exposed so that the generator's own truth (how the skin changes per year or
// per BMI unit) can be computed by changing one label.
void add_macro_weights(const TargetCatalog& catalog, const SubjectLabels& labels, std::vector<double>* weights);
void add_bmi_weights(const TargetCatalog& catalog, const SubjectLabels& labels, std::vector<double>* weights);

}  // namespace facesculpt
