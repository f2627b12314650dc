// The whole MakeHuman character the stand-in corpus is cut from (docs/design.md#character): the
// hm08 body, the default skeleton and its weights, the macro targets over the body and the
// eyeball proxy, read from the open data and written beside the corpus' subjects
// (OUT/character/, docs/corpus.md, the character/ folder) for the model to carry.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

#include "corpus/makehuman_head.h"
#include "model/character_rig.h"
#include "result.h"

namespace facesculpt {

// Reads makehuman/rigs/default.mhskel, default_weights.mhw, the macro targets that `config`'s
// mix uses (targets/macrodetails) and eyes/low-poly with its material's texture under
// `data_dir`, on `head`'s base mesh. CharacterRig::mean is left for the model to set.
Result<CharacterRig> load_makehuman_character(const std::filesystem::path& data_dir, const MakeHumanHead& head,
                                              const nlohmann::json& config);

// Writes DIR/character/{rig.json, body.obj, body_uv.txt, macro/<name>.target, eyes.png}.
Status write_character(const std::filesystem::path& dir, const CharacterRig& rig);

}  // namespace facesculpt
