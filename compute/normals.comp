#version 450
// Smooth vertex normals of the blended face: the area-weighted sum of the incident
// triangles' normals (cross products), normalized, as engine/mesh vertex_normals.
#include "common.glsl"

// Everything read through texel views (the positions blend wrote in the dispatch before):
// inside this loop a storage-buffer load would be a loop over the SIMD lanes on lavapipe, per
// component.
vec3 position(uint v) { return texelFetch(face_t, int(2u * v)).xyz; }

void vertex(uint v) {
  vec3 n = vec3(0);
  const uint i1 = texelFetch(vertex_tri_offset_t, int(v + 1u)).x;
  for (uint i = texelFetch(vertex_tri_offset_t, int(v)).x; i < i1; ++i) {
    const uvec4 t = texelFetch(triangles_t, int(texelFetch(vertex_tri_t, int(i)).x));
    const vec3 a = position(t.x);
    n += cross(position(t.y) - a, position(t.z) - a);
  }
  const float l = length(n);
  face[v].normal = vec4(l > 0.0 ? n / l : vec3(0), 0.0);
}

void main() {  // kVertexGroup vertices per workgroup
  for (uint t = gl_LocalInvocationIndex; t < kVertexGroup; t += LANES) {
    const uint v = gl_WorkGroupID.x * kVertexGroup + t;
    if (v < V) vertex(v);
  }
}
