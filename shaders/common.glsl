// Declarations shared by the character and backdrop shaders.
#include "interface.h"

layout(set = PROSODY_SET_FRAME, binding = PROSODY_BINDING_SCENE, std140) uniform SceneBlock {
  SceneUniforms scene;
};

layout(constant_id = PROSODY_CONSTANT_ENCODE_SRGB) const bool kEncodeSrgb = false;

// Linear to sRGB (IEC 61966-2-1). The curve is a fit in x^(1/2), x^(1/4) and x^(1/8) (three square
// roots, which llvmpipe does in one instruction each, where pow() is a log and an exp): within 0.01 of
// an 8-bit step of the exact curve, so the stored byte is the exact curve's, but for values within
// that of a rounding boundary (0.5% of them, off by one).
vec3 encodeSrgb(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  vec3 s1 = sqrt(c), s2 = sqrt(s1), s3 = sqrt(s2);
  vec3 curve = 0.6539114118 * s1 + 0.6888841998 * s2 - 0.3186181397 * s3 - 0.0201757860 * c - 0.0040333235;
  return mix(c * 12.92, curve, step(0.0031308, c));
}

// What the colour attachment stores: linear, or encoded here for a UNORM view of an sRGB image.
vec4 attachmentColor(vec3 linear, float alpha) {
  return vec4(kEncodeSrgb ? encodeSrgb(linear) : linear, alpha);
}
