// Seeded random sequences of ordinary edits, and what they leave (docs/quality.md#sequences):
// face triangles turned over against the mean face (a fold) and bone vertices that were under
// the skin at rest and came out through it. The paper's promise is that even crude edits give
// a plausible face; an artist sees a fold or a tooth through the lip at once.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "editor/editor.h"
#include "model/model.h"
#include "result.h"
#include "solver/solver.h"

namespace facesculpt {

struct EditSequenceOptions {
  int sequences = 16;
  int ops = 12;       // per sequence
  uint64_t seed = 1;  // sequence i draws its ops from seed + i, and its editor's holds too
  int threads = 0;    // for the under-the-skin check (0: the machine's cores)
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
  int ops = 0;  // applied (all of them, unless one failed: error says why)
  std::string error;
  int most_turned = 0;    // face triangles turned over (cos <= 0 against the mean face), most after one op
  std::string turned_at;  // that op ("3 drag") and the landmarks nearest most of its turned triangles
  double worst_cos = 1;   // the least cosine of any triangle's normal against the mean face's
  // Triangles folded back onto their own face: the normal against the mean of its edge
  // neighbours' normals on the same face (cos <= 0), where on the mean face it was not; most
  // after one op, and where (a crease wall can turn against the mean face without folding).
  int most_folded = 0;
  std::string folded_at;
  double under_skin = 1;  // the least share, after any op, of the bone vertices under the skin at rest still under it
  std::string under_skin_at;  // that op
  // Per op, in order: the op as a session's JSON and what it left ("turned 3, folded 1, under
  // the skin 99.81%"), for `eval --sequences N --trace`.
  std::vector<std::string> steps;
};

// The ops of one sequence, drawn as EditSequenceFigure says, for the editor they are applied
// to in order. Sliders, bone modes and the jaw's pose are relative to the editor's baked state,
// and every change of mode bakes, so values drawn per op would add up over a sequence (three
// jaw openings with drags between them open it by up to 30 degrees). The ordinary bounds are
// on the face's state: the generator keeps the totals since the mean face (what earlier bakes
// took in) and draws each op's total within the bounds, handing the editor the difference.
class OrdinaryEdits {
 public:
  OrdinaryEdits(const Model& model, uint64_t seed);
  // The next op for `editor`; *kind is "drag", "semantic", "bone", "jaw" or "symmetry".
  EditOp next(const Editor& editor, std::string* kind);

 private:
  static constexpr int kBoneModes = 3;  // the bone modes drawn: each bone's first three
  // An op of `mode` bakes what the editor's current mode holds: it joins the totals.
  void bake_if_leaving(const Editor& editor, EditMode mode);
  double uniform(double lo, double hi);
  double normal();
  const Model& model_;
  std::mt19937_64 rng_;
  std::vector<std::string> landmarks_;
  bool symmetry_ = false;
  std::map<std::string, double> baked_sliders_;
  double baked_pc_[2][kBoneModes] = {};
  Vec3 baked_translate_ = Vec3::Zero();
  double baked_open_ = 0;
};

// `solver`: the backend the editor solves on (the CPU reference where null). `progress` may be
// empty.
Result<std::vector<EditSequenceFigure>> edit_sequences(const Model& model, const EditSequenceOptions& options,
                                                       Solver* solver = nullptr,
                                                       const std::function<void(const std::string&)>& progress = {});

}  // namespace facesculpt
