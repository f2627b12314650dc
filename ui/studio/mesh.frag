#version 450
// Two-sided Lambert with a little ambient: the mesh's own colour (or its vertex's), lit from the
// viewer's side.
layout(location = 0) in vec3 n;
layout(location = 1) in vec3 rgb;
layout(push_constant) uniform Push {
  mat4 clip_from_head;
  vec4 color;
  vec4 offset;
  vec4 light;
} pc;
layout(location = 0) out vec4 out_color;

void main() {
  const float l = abs(dot(normalize(n), normalize(pc.light.xyz)));
  out_color = vec4(rgb * (0.25 + 0.75 * l), pc.color.a);
}
