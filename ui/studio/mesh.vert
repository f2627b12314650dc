#version 450
// A lit mesh straight from a vertex buffer of {vec4 position, vec4 normal} (32 bytes): the
// solver's blended face, or a bone.
layout(location = 0) in vec4 position;
layout(location = 1) in vec4 normal;
layout(push_constant) uniform Push {
  mat4 clip_from_head;  // Vulkan clip space
  vec4 color;           // rgb, alpha
  vec4 offset;          // xyz: where this mesh sits (the bones beside the face); w: its scale
  vec4 light;           // xyz: towards the light (head frame)
} pc;
layout(location = 0) out vec3 n;

void main() {
  gl_Position = pc.clip_from_head * vec4(position.xyz * pc.offset.w + pc.offset.xyz, 1.0);
  n = normal.xyz;
}
