// Where the anatomical term samples the skin, and the skin area each site stands for, so that
// the term's stiffness does not depend on how densely it is sampled
// (docs/design.md#anatomy-weight).
#pragma once

#include <vector>

#include "mesh.h"

namespace facesculpt {

// `count` sites spread evenly over the candidates by farthest-point sampling: the first
// candidate, then each time the candidate farthest (Euclidean) from every site so far, the
// lowest index on a tie. Even in space whatever the mesh's density, which the template's vertex
// order is not.
//   V           #V by 3 vertex positions
//   candidates  #C vertex indices
// Returns min(count, #C) distinct vertex indices, ascending.
std::vector<int> farthest_point_sites(const std::vector<Vec3>& V, const std::vector<int>& candidates, size_t count);

// The area each site stands for: every covered vertex joins the site nearest to it along the
// mesh's edges through covered vertices (a multi-source Dijkstra: geodesic Voronoi cells on the
// sampled skin), and a site's area is the sum of its cell's vertex areas. Covered vertices that
// no site reaches through covered ones belong to no cell.
//   V        #V by 3 vertex positions
//   T        #T triangles
//   covered  #V flags: the skin the sites sample
//   sites    #S distinct vertex indices, each covered
// Returns #S areas (mm^2 for a face in mm), each at least its own vertex's area.
std::vector<double> site_areas(const std::vector<Vec3>& V, const std::vector<Triangle>& T,
                               const std::vector<char>& covered, const std::vector<int>& sites);

}  // namespace facesculpt
