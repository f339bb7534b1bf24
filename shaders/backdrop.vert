#version 450
// One triangle that covers the screen at the far plane (depth 1, where the clear leaves nothing
// drawn); the fragment shader traces the backdrop and floor per pixel.
layout(location = 0) out vec2 outNdc;

void main() {
  vec2 corner = vec2(float((gl_VertexIndex << 1) & 2), float(gl_VertexIndex & 2));
  outNdc = corner * 2.0 - 1.0;
  gl_Position = vec4(outNdc, 1.0, 1.0);
}
