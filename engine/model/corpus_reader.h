// Reads a corpus directory in the documented format (docs/corpus.md): the stand-in or a
// studio's own scans. Every subject's parts are checked against corpus.json's counts and
// topology hashes.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "mesh.h"
#include "model/character_rig.h"
#include "model/expression.h"
#include "model/helper_mesh.h"
#include "result.h"

namespace facesculpt {

struct CorpusSubject {
  std::string id;
  double age = 0;  // years
  bool male = false;
  int ethnicity = 0;                   // 0 african, 1 asian, 2 caucasian
  double bmi = 0;                      // kg/m^2
  std::vector<Vec3> face, skull, jaw;  // positions in the parts' shared topologies
};

struct CorpusData {
  std::vector<std::vector<int>> face_F, skull_F, jaw_F;
  std::vector<CorpusSubject> subjects;
  std::map<std::string, int> landmarks;  // name -> face vertex
  // Optional in the format (docs/corpus.md): empty when corpus.json names none.
  std::vector<Vec2> face_uv;            // #V texture coordinates of the face topology
  std::vector<HelperMesh> helpers;      // eyes, teeth, tongue at the corpus' mean head (no anchors)
  std::vector<Expression> expressions;  // on the corpus' mean head (the mean of all its subjects)
  CharacterRig character;               // the whole character around the head, or empty
};

// A texture coordinate file: "u v" per line, `expected` lines.
Result<std::vector<Vec2>> read_uvs(const std::filesystem::path& path, size_t expected);

// `progress(done, total)` may be empty.
Result<CorpusData> read_corpus(const std::filesystem::path& dir, const std::function<void(int, int)>& progress = {});

}  // namespace facesculpt
