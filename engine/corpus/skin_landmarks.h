// Named anatomical landmarks on a face mesh (+Y up, +Z forward, midline at x = 0), found from
// its geometry: the midline profile (nose tip, nasion, lips, chin), the eye openings (eye
// corners) and the mouth opening (mouth corners). Side suffix _l is the subject's left (+X).
#pragma once

#include <string>
#include <vector>

#include "mesh.h"
#include "result.h"

namespace facesculpt {

struct Landmark {
  std::string name;
  int vertex = -1;
};

// Landmarks found from the skin alone. Errors say which feature could not be found.
Result<std::vector<Landmark>> find_skin_landmarks(const Mesh& skin);

// Index of the landmark called `name`, or -1.
int landmark_vertex(const std::vector<Landmark>& landmarks, const std::string& name);

}  // namespace facesculpt
