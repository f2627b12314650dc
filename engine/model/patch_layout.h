// Overlapping patches over the face: geodesic farthest-point seeds, geodesic Voronoi cores, and
// each core grown by a band so neighbouring patches share vertices; smooth blending weights.
#pragma once

#include <cstdint>
#include <vector>

#include "mesh.h"

namespace facesculpt {

struct PatchLayout {
  std::vector<int> seeds;                    // #K seed vertices
  std::vector<int> core;                     // #V: the patch whose core holds each vertex
  std::vector<std::vector<int>> vertices;    // #K lists of vertices (core + band), ascending
  std::vector<std::vector<double>> weight;   // #K lists: blending weight of the patch at each of its
                                             // vertices; the weights of a vertex sum to 1
  std::vector<std::vector<int>> neighbours;  // #K ascending lists of patches sharing a vertex
  std::vector<int> partner;                  // #K: the patch that is each one's mirror image (itself
                                             // on the midline); empty for an asymmetric layout
};

// A region where patches overlap more: the patches whose core's centroid lies within `radius`
// (mm) of `centre` grow their core by `band` instead of the layout's.
struct BandRegion {
  Vec3 centre = Vec3::Zero();
  double radius = 0;
  double band = 0;
};

struct LayoutOptions {
  int patches = 165;  // K
  // Overlap width relative to the mean core radius (0.5: half a radius, at least 1.5 edges).
  double band = 0.5;
  uint64_t seed = 1;  // picks the first farthest-point seed
  // #V, an involution: the vertex at each vertex's mirror image; empty for an asymmetric layout.
  std::vector<int> mirror;
  // Bands of their own where a region needs them (docs/design.md#folds); the first region that
  // holds a core's centroid decides.
  std::vector<BandRegion> regions;
};

// Patches on mesh (V, F). Distances are geodesic along edges, each edge weighing half its
// relative length and half one hop. With a mirror map the layout is mirror-symmetric: seeds
// come in mirror pairs (a midline seed is its own), and each patch's vertices and weights are
// the mirror image of its partner's (docs/design.md#symmetry); `regions` must then come
// in mirror pairs too.
PatchLayout layout_patches(const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F,
                           const LayoutOptions& options);

}  // namespace facesculpt
