// Reads a corpus' character (OUT/character/rig.json and the files it names, docs/corpus.md, the character/ folder)
// and checks every index in it.
#pragma once

#include <filesystem>

#include "model/character_rig.h"
#include "result.h"

namespace facesculpt {

// `face_vertices`: the corpus face's vertex count (#V0), which face_body_index must match.
// CharacterRig::mean is left at its default (the model sets it from its training subjects).
Result<CharacterRig> read_character(const std::filesystem::path& rig_json, size_t face_vertices);

// Every index of `rig` in range and every count consistent; `where` names the source.
Status check_character(const CharacterRig& rig, size_t face_vertices, const std::string& where);

}  // namespace facesculpt
