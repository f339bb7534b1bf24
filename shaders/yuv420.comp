#version 450
// The frame as H.264 takes it: Rec. ITU-R BT.709 Y'CbCr in limited range (Y' 16-235, Cb and Cr
// 16-240), 4:2:0, from the sRGB-encoded R'G'B' the renderer stores (read through the UNORM view, so
// exactly the stored bytes). Each invocation converts a block of 8x2 pixels: its 16 luma samples and
// the 4 chroma samples of its four 2x2 cells, each cell's mean, written as whole 32-bit words (4
// bytes of a row each), so no two invocations write the same word. Rounding is to nearest, as
// swscale's accurate rounding does.
#extension GL_GOOGLE_include_directive : require
#include "interface.h"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = PROSODY_BINDING_PLANES_FRAME) uniform sampler2D frame;
layout(set = 0, binding = PROSODY_BINDING_PLANES_OUT, std430) writeonly buffer PlanesBlock {
  uint words[];
};
layout(push_constant) uniform Block {
  PlanesConstants pc;
};

const vec3 kLuma = vec3(0.2126, 0.7152, 0.0722);  // Kr, Kg, Kb

uint toByte(float v) { return uint(clamp(v + 0.5, 0.0, 255.0)); }

ivec2 origin;
ivec2 last;

vec3 rgbAt(int x, int y) { return texelFetch(frame, min(origin + ivec2(x, y), last), 0).rgb; }
uint lumaOf(vec3 rgb) { return toByte(16.0 + 219.0 * dot(kLuma, rgb)); }

// Straight-line code, no arrays: llvmpipe keeps an array indexed in a loop in memory, per lane.
// One 2x2 cell: its four luma bytes (placed at `shift` in the two rows' words) and its chroma.
void cell(int x, uint shift, inout uint row0, inout uint row1, inout uint cb, inout uint cr, uint chromaShift) {
  const vec3 a = rgbAt(x, 0), b = rgbAt(x + 1, 0), c = rgbAt(x, 1), d = rgbAt(x + 1, 1);
  row0 |= (lumaOf(a) | (lumaOf(b) << 8u)) << shift;
  row1 |= (lumaOf(c) | (lumaOf(d) << 8u)) << shift;
  const vec3 mean = 0.25 * (a + b + c + d);
  const float y = dot(kLuma, mean);
  cb |= toByte(128.0 + 224.0 * (mean.b - y) / (2.0 * (1.0 - kLuma.b))) << chromaShift;
  cr |= toByte(128.0 + 224.0 * (mean.r - y) / (2.0 * (1.0 - kLuma.r))) << chromaShift;
}

void main() {
  const uvec2 block = gl_GlobalInvocationID.xy;
  if (block.x >= pc.blocksX || block.y >= pc.blocksY) return;
  origin = ivec2(pc.originX + 8u * block.x, pc.originY + 2u * block.y);
  last = ivec2(pc.width, pc.height) - 1;
  uint a0 = 0u, a1 = 0u, b0 = 0u, b1 = 0u, cb = 0u, cr = 0u;  // luma words: row 0 and 1, left (a) and right (b)
  cell(0, 0u, a0, a1, cb, cr, 0u);
  cell(2, 16u, a0, a1, cb, cr, 8u);
  cell(4, 0u, b0, b1, cb, cr, 16u);
  cell(6, 16u, b0, b1, cb, cr, 24u);
  const uint row0 = (uint(origin.y) * pc.yStride + uint(origin.x)) / 4u;
  words[row0] = a0;
  words[row0 + 1u] = b0;
  words[row0 + pc.yStride / 4u] = a1;
  words[row0 + pc.yStride / 4u + 1u] = b1;
  const uint chroma = (uint(origin.y) / 2u * pc.cStride + uint(origin.x) / 2u) / 4u;
  words[pc.cbOffset / 4u + chroma] = cb;
  words[pc.crOffset / 4u + chroma] = cr;
}
