// Builds the stand-in corpus in memory (skin, skull and jaw per subject, in shared topologies,
// with labels) and writes it in the documented on-disk format (docs/corpus.md).
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "corpus/bone_template.h"
#include "corpus/fold_relaxation.h"
#include "corpus/ict_correspondence.h"
#include "corpus/skin_landmarks.h"
#include "corpus/subject_draw.h"
#include "mesh.h"
#include "model/character_rig.h"
#include "model/expression.h"
#include "model/helper_mesh.h"
#include "result.h"

namespace facesculpt {

// stage, done, total. Called from one thread at a time.
using Progress = std::function<void(const std::string& stage, int done, int total)>;

struct CorpusOptions {
  std::filesystem::path data_dir;
  int subjects = 240;
  uint64_t seed = 1;
  nlohmann::json config;  // assets/stand_in_corpus.json
  int threads = 2;
  // The ICT identity modes' spread per subject (docs/corpus.md#ict): weights N(0, s^2); 0 adds
  // none. The ICT model's own spread is 1.
  double ict_identity_sd = 0;
  Progress progress;  // may be empty
};

struct Corpus {
  // Shared topologies.
  std::vector<std::vector<int>> face_F, skull_F, jaw_F;
  int cranium_vertices = 0, maxilla_vertices = 0, frontal_vertices = 0;  // skull = cranium, maxilla, frontal
  double completion_icp_rms_mm = 0;
  // Per subject s: positions in mm, one common head frame.
  std::vector<SubjectDraw> draws;                   // #S labels and target weights
  std::vector<std::vector<Vec3>> face, skull, jaw;  // #S x #V
  std::vector<int> pushed;                          // #S bone vertices pushed behind the skin
  std::vector<FoldRelaxation> relaxed;              // #S the folds relaxed out of each skin
  std::vector<Vec3> thickness_basis;      // #V: skin offset per unit thickness factor (thickness direction times t_eff)
  std::vector<Landmark> landmarks;        // on the face topology
  std::vector<std::string> target_names;  // #targets, for draws[s].weights
  std::vector<Vec2> face_uv;              // #V texture coordinates of the template
  std::vector<HelperMesh> helpers;        // eyes, teeth, tongue at the mean head
  BoneRegistration registration;
  // The ICT face (docs/corpus.md#ict), when DATA/ict has it: the correspondence with the template
  // skin, and its expressions transferred onto the mean head.
  bool has_ict = false;
  IctCorrespondence ict;
  std::vector<Expression> expressions;              // #E on the face topology
  std::vector<double> expression_vs_mapped_rms_mm;  // #E the transfer against the mapped ICT offsets
  double ict_identity_sd = 0;
  int removed_interior = 0;
  // The whole MakeHuman character (docs/corpus.md, the character/ folder), when DATA has its rig; empty
  // otherwise.
  CharacterRig character;
  uint64_t seed = 0;
  std::filesystem::path data_dir;  // where the sources were read (for notices)
};

Result<Corpus> build_corpus(const CorpusOptions& options);

// Reads assets/stand_in_corpus.json (or `path`).
Result<nlohmann::json> load_corpus_config(const std::filesystem::path& path);

// Writes OUT/{subjects.csv, targets.csv, corpus.json, report.json, <id>/{face,skull,jaw}.obj,
// face_uv.txt, helpers/<name>.obj and helpers/<name>_uv.txt, character/...}
// into a staging directory renamed to `out` at the end; `report` is the measured sanity report.
Status write_corpus(const Corpus& corpus, const nlohmann::json& report, const std::filesystem::path& out, bool replace,
                    const Progress& progress);

}  // namespace facesculpt
