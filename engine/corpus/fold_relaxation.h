// Takes the folds out of a stand-in subject. MakeHuman's targets, summed at the weights a subject
// draws, turn the walls of the creases at the eye and mouth corners over against the corpus'
// mean and fold a few triangles back onto the face; a registered scan (a template fitted to a
// surface with a smoothness prior) has no such folds, so the stand-in must not either. Where a
// subject folds, its displacement from a fold-free reference shape is smoothed over the
// neighbourhood until no triangle is folded or turned, and then each smoothed region is taken
// back towards the drawn shape as far as it stays so (docs/corpus.md#folds).
#pragma once

#include <vector>

#include "mesh.h"

namespace facesculpt {

struct FoldRelaxationOptions {
  // A triangle is bad when n(X) . n(base) <= min_cos |n(X)| |n(base)| (turned 72.5 degrees or
  // more at 0.3), or folded back onto the triangles around it (mesh_folds.h) where it is not on
  // `base` already. The margin is for
  // the corpus' final mean, which differs from `base` by the thickness offsets and the
  // relaxation itself: at 0 a default corpus still had 100 of 240 subjects with triangles
  // turned against its final mean, at 0.3 none.
  double min_cos = 0.3;
  int rings = 2;         // vertex rings around the bad triangles that are smoothed
  int sweeps = 4;        // smoothing sweeps per round
  int max_rounds = 200;  // the region grows by a ring every 10 rounds that leave a bad triangle
};

struct FoldRelaxation {
  int bad_before = 0;  // bad triangles on the subject as drawn
  int bad_after = 0;   // left after the relaxation (0 unless max_rounds ran out)
  int rounds = 0;
  int vertices_moved = 0;
  double largest_move_mm = 0;
};

// Relaxes X's displacement from base where X is bad:
//   d = X - base;  d_v <- mean_{u ~ v} d_u  for v within `rings` of a bad triangle, the rest fixed;
//   repeated until no triangle is bad; then per connected region of moved vertices
//   X = X_drawn + t (X_relaxed - X_drawn) with the least t in {1/64, ..., 1} that keeps it so.
//   T     #T triangles of both shapes
//   base  #V reference positions, fold-free (the corpus passes its composed skins' mean)
//   X     #V subject positions, relaxed in place
FoldRelaxation relax_folds(const std::vector<Triangle>& T, const std::vector<Vec3>& base, std::vector<Vec3>* X,
                           const FoldRelaxationOptions& options = {});

}  // namespace facesculpt
