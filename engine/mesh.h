// Polygon meshes (triangles and quads) in millimetres, and the few operations every part of the
// pipeline needs on them.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace facesculpt {

using Vec3 = Eigen::Vector3d;

struct Mesh {
  std::vector<Vec3> V;              // #V vertex positions
  std::vector<std::vector<int>> F;  // #F polygons, 0-based vertex indices, counter-clockwise
};

struct Triangle {
  int a, b, c;
};

// Fan-triangulates every polygon: #T triangles.
std::vector<Triangle> triangulate(const std::vector<std::vector<int>>& F);

// Area-weighted per-vertex normals (unit length; zero for isolated vertices).
std::vector<Vec3> vertex_normals(const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F);

// The area each vertex stands for: a third of each incident triangle's (mm^2 for a face in mm).
//   V  #V by 3 vertex positions
//   T  #T triangles
// Returns #V areas (0 for isolated vertices); they sum to the surface's area.
std::vector<double> vertex_areas(const std::vector<Vec3>& V, const std::vector<Triangle>& T);

// Keeps the listed vertices (old indices, any order) and the faces whose vertices are all kept;
// returns the new mesh and writes old -> new (-1 when dropped) into `remap` if given.
Mesh submesh(const Mesh& m, const std::vector<int>& keep_vertices, std::vector<int>* remap = nullptr);

// Vertex indices of the largest edge-connected component.
std::vector<int> largest_component(const Mesh& m);

// Boundary loops as ordered vertex lists (each boundary edge used once, face orientation kept).
std::vector<std::vector<int>> boundary_loops(const std::vector<std::vector<int>>& F);

// The boundary loops of a face's openings (eyes, mouth): all of them but the lowest (the neck
// cut).
std::vector<std::vector<int>> opening_loops(const std::vector<Vec3>& V, const std::vector<std::vector<int>>& F);

// A hash of the face lists (and vertex count) that identifies a topology: FNV-1a 64 bit.
uint64_t topology_hash(int vertex_count, const std::vector<std::vector<int>>& F);

// Axis-aligned bounds.
void bounds(const std::vector<Vec3>& V, Vec3* lo, Vec3* hi);

}  // namespace facesculpt
