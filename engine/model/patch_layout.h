// Overlapping patches over the face: geodesic farthest-point seeds, geodesic Voronoi cores, and
// each core grown by a band so neighbouring patches share vertices; smooth blending weights.
#pragma once

#include <cstdint>
#include <vector>

#include "mesh.h"

namespace facesculpt {

struct PatchLayout {
  std::vector<int> seeds;                   // #K seed vertices
  std::vector<int> core;                    // #V: the patch whose core holds each vertex
  std::vector<std::vector<int>> vertices;   // #K lists of vertices (core + band), ascending
  std::vector<std::vector<double>> weight;  // #K lists: blending weight of the patch at each of its
                                            // vertices; the weights of a vertex sum to 1
  std::vector<std::vector<int>> neighbours; // #K ascending lists of patches sharing a vertex
  std::vector<int> partner;                 // #K: the patch that is each one's mirror image (itself
                                            // on the midline); empty for an asymmetric layout
};

// K patches on mesh (V, F). Distances are geodesic along edges, each edge weighing half its
// relative length and half one hop. `band` is the overlap width relative to the mean core
// radius (0.5: half a radius, at least 1.5 edges); `seed` picks the first farthest-point seed.
// With `mirror` (#V, an involution: the vertex at each vertex's mirror image) the layout is
// mirror-symmetric: seeds come in mirror pairs (a midline seed is its own), and each patch's
// vertices and weights are the mirror image of its partner's (docs/design.md#symmetry).
PatchLayout layout_patches(const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F, int K, double band,
                           uint64_t seed, const std::vector<int>& mirror = {});

}  // namespace facesculpt
