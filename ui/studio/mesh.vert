#version 450
// A lit mesh straight from a vertex buffer of {vec4 position, vec4 normal} (32 bytes): the
// solver's blended face, or a bone. With light.w = 1 the normal's w carries the vertex's colour,
// 8-bit RGB packed as r * 65536 + g * 256 + b (exact in a float): the eyes' iris, sampled from
// its texture at their vertices, without a second vertex layout or a texture binding.
layout(location = 0) in vec4 position;
layout(location = 1) in vec4 normal;
layout(push_constant) uniform Push {
  mat4 clip_from_head;  // Vulkan clip space
  vec4 color;           // rgb, alpha
  vec4 offset;          // xyz: where this mesh sits (the bones beside the face); w: its scale
  vec4 light;           // xyz: towards the light (head frame); w: 1 for per-vertex colours
} pc;
layout(location = 0) out vec3 n;
layout(location = 1) out vec3 rgb;

void main() {
  gl_Position = pc.clip_from_head * vec4(position.xyz * pc.offset.w + pc.offset.xyz, 1.0);
  n = normal.xyz;
  if (pc.light.w > 0.5) {
    const uint c = uint(normal.w);
    rgb = vec3(float((c >> 16) & 255u), float((c >> 8) & 255u), float(c & 255u)) / 255.0;
  } else {
    rgb = pc.color.rgb;
  }
}
