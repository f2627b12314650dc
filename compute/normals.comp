#version 450
// Smooth vertex normals of the blended face: the area-weighted sum of the incident
// triangles' normals (cross products), normalized, as engine/mesh vertex_normals.
#include "common.glsl"

void vertex(uint v) {
  vec3 n = vec3(0);
  for (uint i = vertex_tri_offset[v]; i < vertex_tri_offset[v + 1u]; ++i) {
    const uvec4 t = triangles[vertex_tri[i]];
    const vec3 a = face[t.x].position.xyz;
    n += cross(face[t.y].position.xyz - a, face[t.z].position.xyz - a);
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
