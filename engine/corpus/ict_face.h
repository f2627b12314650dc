// The ICT Face Model Light (ICT-FaceKit, MIT; docs/corpus.md#ict): a neutral head measured from
// light-stage scans, 100 identity modes and 53 ARKit-named expression shapes on one topology.
// Only the skin is read: the face and the head-and-neck parts (the eyes, teeth and sockets are
// other parts), in millimetres, +Y up, +Z forward, +X the subject's left.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "mesh.h"
#include "result.h"

namespace facesculpt {

struct IctFace {
  Mesh skin;                                   // #V positions (mm) and the polygons of the face and head parts
  int face_vertices = 0;                       // vertices [0, face_vertices) are the face part
  std::vector<int> landmarks68;                // 68 vertex indices, iBUG / Multi-PIE layout
  std::vector<std::string> expression_names;   // #E ARKit names
  std::vector<std::vector<Vec3>> expressions;  // #E x #V offsets from the neutral at weight 1 (mm)
  std::vector<std::vector<Vec3>> identity;     // #K x #V modes (mm); empty unless asked for
};

// Reads DIR/{model.json, neutral.obj, expression_deltas.i16.gz} and, with `identity`,
// identity_deltas.i16.gz. Errors name the file and what is wrong.
Result<IctFace> load_ict_face(const std::filesystem::path& dir, bool identity);

}  // namespace facesculpt
