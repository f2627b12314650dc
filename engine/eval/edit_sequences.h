// Seeded random sequences of ordinary edits, and what they leave (docs/quality.md#sequences):
// face triangles turned over against the mean face (a fold) and bone vertices that were under
// the skin at rest and came out through it. The paper's promise is that even crude edits give
// a plausible face; an artist sees a fold or a tooth through the lip at once.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "model/model.h"
#include "result.h"
#include "solver/solver.h"

namespace facesculpt {

struct EditSequenceOptions {
  int sequences = 16;
  int ops = 12;        // per sequence
  uint64_t seed = 1;   // sequence i draws its ops from seed + i, and its editor's holds too
  int threads = 0;     // for the under-the-skin check (0: the machine's cores)
};

// One sequence. Ordinary edits, drawn evenly from five kinds:
// - a drag of a random landmark by 2-10 mm in a random direction, default regions (15/40 mm);
// - a global semantic slider moved by up to a quarter of the corpus' range either way (so the
//   face stays within the middle half of it about the mean);
// - a bone mode (skull or jaw, one of the first three) set within 2 standard deviations;
// - the jaw opened by 0-10 degrees and moved by up to 3 mm;
// - symmetry switched (the drags after it mirrored).
struct EditSequenceFigure {
  uint64_t seed = 0;
  int ops = 0;                 // applied (all of them, unless one failed: error says why)
  std::string error;
  int most_turned = 0;         // face triangles turned over (cos <= 0 against the mean face), most after one op
  std::string turned_at;       // that op ("3 drag") and the landmarks nearest most of its turned triangles
  double worst_cos = 1;        // the least cosine of any triangle's normal against the mean face's
  // Triangles folded back onto their own face: the normal against the mean of its edge
  // neighbours' normals on the same face (cos <= 0), where on the mean face it was not; most
  // after one op, and where (a crease wall can turn against the mean face without folding).
  int most_folded = 0;
  std::string folded_at;
  double under_skin = 1;       // the least share, after any op, of the bone vertices under the skin at rest still under it
  std::string under_skin_at;   // that op
};

// `solver`: the backend the editor solves on (the CPU reference where null). `progress` may be
// empty.
Result<std::vector<EditSequenceFigure>> edit_sequences(const Model& model, const EditSequenceOptions& options,
                                                       Solver* solver = nullptr,
                                                       const std::function<void(const std::string&)>& progress = {});

}  // namespace facesculpt
